#pragma once
// synthesize: a new parcel layer built up in the style of a dictionary, each parcel given the
// word that fits it best within eps.
#include <string>
#include <vector>

#include "core/progress.hpp"
#include "run/algorithms/parameters.hpp"
#include "run/context.hpp"

namespace urbandict::run::algorithms {

std::string run(const synthesize_params& parameters, context& c, const progress& progress);

// The one result a synthesis writes. `request` holds `parameters`.
std::vector<eps_result> results(const synthesize_params& parameters, const request::run_request& request);

}  // namespace urbandict::run::algorithms
