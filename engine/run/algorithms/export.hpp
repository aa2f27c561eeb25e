#pragma once
// export: a build's result in the formats planners open, or in 3D. Reads the result only.
#include <string>

#include "core/progress.hpp"
#include "run/algorithms/parameters.hpp"
#include "run/context.hpp"

namespace urbandict::run::algorithms {

std::string run(const export_params& parameters, context& c, const progress& progress);

}  // namespace urbandict::run::algorithms
