#include "similarity/detail/size_window.hpp"

#include <algorithm>
#include <numeric>

namespace urbandict::similarity::detail {

radius_order::radius_order(const std::vector<prepared>& all) : order(all.size()), position(all.size()) {
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const double ra = all[a].sig->mean_radius, rb = all[b].sig->mean_radius;
    return ra < rb || (ra == rb && a < b);
  });
  for (std::size_t i = 0; i < order.size(); ++i) position[order[i]] = i;
}

void window_query(std::size_t q, std::size_t k, const std::vector<prepared>& all, const knn_options& options,
                  const radius_order& r, std::vector<neighbour>& best, counters& c, const progress& p) {
  best.clear();
  const std::size_t n = all.size();
  if (k == 0 || n < 2) return;
  // 2 x window candidates (at least k), centred on the query where the ends allow.
  const std::size_t m = std::min(n - 1, std::max(2 * static_cast<std::size_t>(std::max(options.window, 0)), k));
  const std::size_t at = r.position[q];
  const std::size_t lo = std::min(at - std::min(at, m / 2), n - 1 - m);
  for (std::size_t i = lo; i <= lo + m; ++i) {
    const std::size_t j = r.order[i];
    if (j == q) continue;
    offer(best, k, as_neighbour(j, exact(all[q], all[j], options.compare, c, p)));
  }
  ++c.queries;
}

}  // namespace urbandict::similarity::detail
