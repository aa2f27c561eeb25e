#pragma once
// cut: a build's result cut at a lower eps (or a number of words) from its stored class tree,
// through the build's own pipeline on the build's inputs and parameters.
#include <string>

#include "core/progress.hpp"
#include "run/algorithms/parameters.hpp"
#include "run/context.hpp"

namespace urbandict::run::algorithms {

// Runs on the build's request of the plan prepare() made (context.prepared.cut).
std::string run(const cut_params& parameters, context& c, const progress& progress);

}  // namespace urbandict::run::algorithms
