#pragma once
// report: the planners' HTML report of a build's (or cut's) result. Reads the result only.
#include <string>

#include "core/progress.hpp"
#include "run/algorithms/parameters.hpp"
#include "run/context.hpp"

namespace urbandict::run::algorithms {

std::string run(const report_params& parameters, context& c, const progress& progress);

}  // namespace urbandict::run::algorithms
