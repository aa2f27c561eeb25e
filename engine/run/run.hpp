#pragma once
// One run of an algorithm: the pipeline io -> geom -> (similarity -> dictionary ->
// reconstruct) -> io, from a JSON request to a JSON report.
#include <string>

#include "core/progress.hpp"

namespace urbandict::run {

// Validates the request, runs its algorithm and returns the report as JSON text. Throws
// urbandict::error (status and message) on failure; a failed or cancelled run leaves no output.
std::string execute(const std::string& request_json, const progress& progress);

// What execute() checks before it reads a feature, without running: the request against its
// schema, inputs that exist and are no special files, output targets that can be written and
// are no input, synthesize's dictionary, the CRS given. Throws urbandict::error as execute()
// would for the same request; returns if a run would get past its checks.
void check(const std::string& request_json);

}  // namespace urbandict::run
