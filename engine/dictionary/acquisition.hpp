#pragma once
// Acquisition sites: the word sites (clusters that hold words) in the order to survey them.
// A site is worth its structures served (every structure instantiated from one of its words,
// anywhere in the city) per metre of its radius: the structures a survey of that compact
// place gives the city, for the ground it has to cover.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "dictionary/discover.hpp"

namespace urbandict::dictionary {

struct acquisition_site {
  std::size_t site = 0;             // index into the sites given
  std::int64_t rank = 0;            // 1..
  double served_per_m = 0;          // structures served / radius_m; NaN for a radius of 0
  std::size_t cumulative_served = 0;  // served by this site and every site ranked before it
  double cumulative_share = 0;      // cumulative_served / structures
};

// Ranked by served per metre of radius, highest first; a site of radius 0 (none in practice: a
// radius includes its structures' reach) before all others; ties by more structures served,
// then by the lower cluster id. `structures`: all of the city's, for the share.
std::vector<acquisition_site> rank_acquisition_sites(const std::vector<cluster_site>& sites, std::size_t structures);

}  // namespace urbandict::dictionary
