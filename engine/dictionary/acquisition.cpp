#include "dictionary/acquisition.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace urbandict::dictionary {

std::vector<acquisition_site> rank_acquisition_sites(const std::vector<cluster_site>& sites, std::size_t structures) {
  const double infinite = std::numeric_limits<double>::infinity();
  auto worth = [&](const cluster_site& s) { return s.radius_m > 0 ? static_cast<double>(s.served) / s.radius_m : infinite; };
  std::vector<std::size_t> order(sites.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const double wa = worth(sites[a]), wb = worth(sites[b]);
    if (wa != wb) return wa > wb;
    if (sites[a].served != sites[b].served) return sites[a].served > sites[b].served;
    return sites[a].id < sites[b].id;
  });
  std::vector<acquisition_site> ranked;
  ranked.reserve(order.size());
  std::size_t served = 0;
  for (const std::size_t i : order) {
    served += sites[i].served;
    const double w = worth(sites[i]);
    ranked.push_back({i, static_cast<std::int64_t>(ranked.size()) + 1, std::isinf(w) ? std::nan("") : w, served,
                      structures > 0 ? static_cast<double>(served) / static_cast<double>(structures) : 0.0});
  }
  return ranked;
}

}  // namespace urbandict::dictionary
