#pragma once
// The size-window method (neighbours.hpp): each structure compared with those nearest it in
// the order of mean radius only. Approximate.
#include <cstddef>
#include <vector>

#include "core/progress.hpp"
#include "similarity/detail/knn_search.hpp"
#include "similarity/neighbours.hpp"

namespace urbandict::similarity::detail {

// Structures in order of mean radius (ties by index), and where each stands in it.
struct radius_order {
  std::vector<std::size_t> order, position;
  explicit radius_order(const std::vector<prepared>& all);
};

// The k nearest of q among the 2 x options.window structures (at least k) around it in radius order.
void window_query(std::size_t q, std::size_t k, const std::vector<prepared>& all, const knn_options& options,
                  const radius_order& r, std::vector<neighbour>& best, counters& c, const progress& p);

}  // namespace urbandict::similarity::detail
