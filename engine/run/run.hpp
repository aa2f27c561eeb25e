#pragma once
// One run of an algorithm: the pipeline io -> geom -> (similarity -> dictionary ->
// reconstruct) -> io, from a JSON request to a JSON report.
#include <string>

#include "core/progress.hpp"

namespace urbandict::run {

// Validates the request, runs its algorithm and returns the report as JSON text. Throws
// urbandict::error (status and message) on failure; a failed or cancelled run leaves no output.
std::string execute(const std::string& request_json, const progress& progress);

}  // namespace urbandict::run
