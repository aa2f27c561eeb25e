#pragma once
// The similarity algorithms of a run (compare, neighbours): structures in, a report section out.
#include <cstdint>

#include <nlohmann/json.hpp>

#include "core/progress.hpp"
#include "geom/structures.hpp"
#include "similarity/align.hpp"
#include "similarity/image_signature.hpp"

namespace urbandict::run {

// The comparison options a request's (validated, defaulted) parameters describe.
similarity::compare_options compare_options_from(const nlohmann::json& parameters);

// The structure holding a parcel FID (any of a joined structure's) or, without parcels, a
// building FID. Throws urbandict::error(status::input_invalid) naming `parameter` and, when
// the feature was rejected, why.
const geom::structure& structure_by_fid(const geom::assembly& built, std::int64_t fid, const std::string& parameter);

// The report's "neighbours" section for neighbours; `images` may be null (no image term).
nlohmann::json neighbours_section(const nlohmann::json& parameters, const geom::assembly& built, const similarity::image_sampler* images,
                                  const progress& progress);

// The report's "comparison" section for compare; `images` may be null (no image term).
nlohmann::json compare_section(const nlohmann::json& parameters, const geom::assembly& built, const similarity::image_sampler* images);

}  // namespace urbandict::run
