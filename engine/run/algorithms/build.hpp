#pragma once
// build: the structures of parcels and buildings, the dictionary of their shapes (a word per
// class within eps) and the city re-instantiated from it; a result per eps when given several.
#include <string>
#include <vector>

#include "core/progress.hpp"
#include "run/algorithms/parameters.hpp"
#include "run/context.hpp"

namespace urbandict::run::algorithms {

std::string run(const build_params& parameters, context& c, const progress& progress);

// The results a build writes: one, or one per eps of a list. `request` holds `parameters`.
std::vector<eps_result> results(const build_params& parameters, const request::run_request& request);

// The build's pipeline on `parameters`, the request's (or, for a cut, its build's): the
// structures assembled, then each result's dictionary, from the queue or from the cut's tree.
std::string build_results(const build_params& parameters, context& c, const progress& progress);

}  // namespace urbandict::run::algorithms
