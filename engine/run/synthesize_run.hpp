#pragma once
// The synthesize algorithm of a run: a build's result and a new parcel layer (already
// assembled into structures) in, the synthetic city's layers and the report's "synthesis"
// section out.
#include <nlohmann/json.hpp>

#include "core/progress.hpp"
#include "geom/geos.hpp"
#include "geom/metric_frame.hpp"
#include "geom/structures.hpp"
#include "io/layer_writer.hpp"
#include "io/result_source.hpp"
#include "run/algorithms/parameters.hpp"

namespace urbandict::run {

// The dictionary to synthesize in the style of: a build's (or cut's) result, the parameters it
// was built with, and the maximum error (the request's eps, else the dictionary's own).
struct style {
  io::result_dataset result;
  algorithms::build_params built_with;  // as the result's run table records them (eps its one value)
  double eps = 0;
};

// Reads the request's result. Throws urbandict::error naming it when it is not a build's output.
style read_style(const algorithms::synthesize_params& parameters);

// Writes synthetic_parcels, synthetic_buildings and unfitted to `output`, appending them to
// `layers`; `frame` is that of the new parcels' CRS. Returns the report's "synthesis" section.
nlohmann::json synthesize_city(const algorithms::synthesize_params& parameters, const style& source, const geom::assembly& built,
                               const geom::geos_context& geos, const geom::proj_context& proj, const geom::metric_frame& frame,
                               io::output_dataset& output, nlohmann::json& layers, nlohmann::json& warnings, const progress& progress);

}  // namespace urbandict::run
