#pragma once
// compare: the aligned distance between two structures, with its terms.
#include <string>

#include "core/progress.hpp"
#include "run/algorithms/parameters.hpp"
#include "run/context.hpp"

namespace urbandict::run::algorithms {

std::string run(const compare_params& parameters, context& c, const progress& progress);

}  // namespace urbandict::run::algorithms
