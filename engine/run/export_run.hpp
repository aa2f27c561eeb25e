#pragma once
// The export algorithm: a build's result in the formats planners open (GeoPackage, Shapefile,
// GeoJSON, CSV with WKT) or in 3D (CityJSON, glTF binary). Reads the result only.
#include <nlohmann/json.hpp>

#include "core/progress.hpp"
#include "run/algorithms/parameters.hpp"

namespace urbandict::run {

// The report's sections of an export (inputs, structures, rejected, output, export); the
// caller adds the versions and warnings. Throws urbandict::error; leaves no output on error.
nlohmann::json export_result(const algorithms::export_params& parameters, const progress& progress);

}  // namespace urbandict::run
