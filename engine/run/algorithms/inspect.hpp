#pragma once
// inspect: what the inputs hold (their CRS, features accepted, repaired and rejected, the
// structures they make) without writing anything.
#include <string>

#include "core/progress.hpp"
#include "run/algorithms/parameters.hpp"
#include "run/context.hpp"

namespace urbandict::run::algorithms {

std::string run(const inspect_params& parameters, context& c, const progress& progress);

}  // namespace urbandict::run::algorithms
