#pragma once
// The planners' report of a result of build (or cut): the result read back (io/result_source),
// its shapes laid out in ground metres, and report/html_report's self-contained HTML written
// whole or not at all.
#include "io/file_output.hpp"
#include <string>

#include <nlohmann/json.hpp>

#include "core/progress.hpp"
#include "io/result_source.hpp"
#include "run/algorithms/parameters.hpp"

namespace urbandict::run {

// Writes the HTML report of `result` complete to a temporary, added to `out` to be published
// at `html_path` (already checked as a target) with the run's other outputs, and returns the
// JSON report's "report" section: what the page shows, in figures. With `raster` (an
// orthophoto), the page also shows the imagery rebuilt from the words (export/atlas.hpp).
nlohmann::json write_html_report(const io::result_dataset& result, const std::string& html_path, io::publication& out,
                                 const progress& progress, const std::string& raster = "");

// Writes the HTML page of a synthesize run (its JSON report's "synthesis" section, in figures)
// complete to a temporary, added to `out` to be published at `html_path` with the GeoPackage;
// returns the JSON report's "report" section (path, bytes).
nlohmann::json write_synthesis_html(const nlohmann::json& synthesis, const std::string& output_path, const std::string& html_path,
                                    io::publication& out);

// The report algorithm: the JSON report without the parameters, the versions and GDAL's
// warnings, which the run adds.
nlohmann::json report_algorithm(const algorithms::report_params& parameters, const progress& progress);

}  // namespace urbandict::run
