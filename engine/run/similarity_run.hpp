#pragma once
// The similarity algorithms of a run (compare, neighbours): structures in, a report section out.
#include <cstdint>

#include <nlohmann/json.hpp>

#include "core/progress.hpp"
#include "geom/structures.hpp"
#include "run/algorithms/parameters.hpp"
#include "similarity/align.hpp"
#include "similarity/image_signature.hpp"

namespace urbandict::run {

// The comparison options an algorithm's parameters describe (build's, compare's, neighbours').
template <class Params>
similarity::compare_options compare_options_from(const Params& p) {
  similarity::compare_options o;
  o.parcel_weight = p.parcel_weight;
  o.building_weight = p.building_weight;
  o.height_weight = p.height_weight;
  o.image_weight = p.image_weight;
  o.mirror = p.mirror;
  o.norm = p.error_norm == algorithms::choice::error_norm::max ? similarity::error_norm::max : similarity::error_norm::rms;
  o.units = p.error_units == algorithms::choice::error_units::relative ? similarity::error_units::relative : similarity::error_units::metres;
  return o;
}

// The structure holding a parcel FID (any of a joined structure's) or, without parcels, a
// building FID. Throws urbandict::error(status::input_invalid) naming `parameter` and, when
// the feature was rejected, why.
const geom::structure& structure_by_fid(const geom::assembly& built, std::int64_t fid, const std::string& parameter);

// The report's "neighbours" section for neighbours; `images` may be null (no image term).
nlohmann::json neighbours_section(const algorithms::neighbours_params& parameters, const geom::assembly& built, const similarity::image_sampler* images,
                                  const progress& progress);

// The report's "comparison" section for compare; `images` may be null (no image term).
nlohmann::json compare_section(const algorithms::compare_params& parameters, const geom::assembly& built, const similarity::image_sampler* images);

}  // namespace urbandict::run
