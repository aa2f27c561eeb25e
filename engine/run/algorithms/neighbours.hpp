#pragma once
// neighbours: the k structures nearest to one in the aligned distance.
#include <string>

#include "core/progress.hpp"
#include "run/algorithms/parameters.hpp"
#include "run/context.hpp"

namespace urbandict::run::algorithms {

std::string run(const neighbours_params& parameters, context& c, const progress& progress);

}  // namespace urbandict::run::algorithms
