#include "similarity/candidate_index.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "similarity/detail/kd_tree.hpp"
#include "similarity/detail/spectral_bounds.hpp"
#include "similarity/neighbours.hpp"

namespace urbandict::similarity {

using detail::bounds;
using detail::check_inputs;
using detail::kd_tree;

// The tree holds the candidates; every structure's features are arranged with the candidates
// first, in the tree's leaf order, so a leaf's candidates are consecutive slots for
// bounds::leaf(), and any structure can be a query.
struct candidate_index::impl {
  bounds features;
  kd_tree tree;
  std::size_t candidates;
  impl(const std::vector<prepared>& all, const std::vector<std::uint32_t>& among, const knn_options& o)
      : features(all, o), tree(features, among), candidates(among.size()) {
    std::vector<std::uint32_t> order = tree.order();
    std::vector<bool> in(all.size(), false);
    for (const std::uint32_t c : order) in[c] = true;
    for (std::uint32_t s = 0; s < all.size(); ++s)
      if (!in[s]) order.push_back(s);
    features.arrange(order);
  }
};

candidate_index::candidate_index(const std::vector<prepared>& all, const std::vector<std::uint32_t>& among, const compare_options& o) {
  check_inputs(all);
  std::vector<std::uint32_t> sorted = among;
  std::sort(sorted.begin(), sorted.end());
  if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end() || (!sorted.empty() && sorted.back() >= all.size()))
    throw std::invalid_argument("candidate_index: the candidates must be distinct structures");
  knn_options options;
  options.compare = o;
  m = std::make_unique<impl>(all, among, options);
}

candidate_index::~candidate_index() = default;

void candidate_index::within(std::size_t query, double radius, std::vector<std::uint32_t>& out) const {
  nearest_within(query, radius, std::numeric_limits<std::size_t>::max(), out);
}

void candidate_index::nearest_within(std::size_t query, double radius, std::size_t limit, std::vector<std::uint32_t>& out) const {
  thread_local std::vector<std::pair<double, std::uint32_t>> bounded;
  nearest_within(query, radius, limit, bounded);
  out.clear();
  out.reserve(bounded.size());
  for (const auto& [bound, j] : bounded) out.push_back(j);
}

void candidate_index::nearest_within(std::size_t query, double radius, std::size_t limit, std::vector<std::pair<double, std::uint32_t>>& out) const {
  out.clear();
  const kd_tree& tree = m->tree;
  if (tree.nodes().empty() || limit == 0) return;
  const bounds& f = m->features;
  const std::size_t qs = f.slot_of(query);
  const double* fq = f.row(qs);
  // Best first: cells in increasing bound; `kept` holds the `limit` of least (bound, index) so
  // far, the largest on top. A cell whose bound is above the radius, or above the largest kept
  // once `limit` are kept, holds none of the answer (a candidate's bound is never below its
  // cell's; at equal bounds a lower index could still enter, so equal cells are opened), so the
  // answer is the `limit` of least bound within the radius, ties to the lower index, whatever
  // the order of the visits.
  using cell_entry = std::pair<double, std::int32_t>;
  using kept_entry = std::pair<double, std::uint32_t>;
  thread_local std::vector<cell_entry> cells;
  thread_local std::vector<kept_entry> kept;
  cells.clear();
  kept.clear();
  const auto nearer_first = [](const cell_entry& a, const cell_entry& b) { return a > b; };
  const auto beyond = [&](double bound) { return bound > radius || (kept.size() == limit && bound > kept.front().first); };
  const auto open = [&](std::int32_t id) {
    const double bound = f.cell(qs, tree.box_distance2(static_cast<std::size_t>(id), fq));
    if (beyond(bound)) return;
    cells.emplace_back(bound, id);
    std::push_heap(cells.begin(), cells.end(), nearer_first);
  };
  open(0);
  while (!cells.empty()) {
    std::pop_heap(cells.begin(), cells.end(), nearer_first);
    const cell_entry top = cells.back();
    cells.pop_back();
    if (beyond(top.first)) break;  // every cell left is at least as far
    const kd_tree::node& n = tree.nodes()[static_cast<std::size_t>(top.second)];
    if (n.left >= 0) {
      open(n.left);
      open(n.right);
      continue;
    }
    for (std::uint32_t first = n.begin; first < n.end; first += bounds::leaf_capacity) {
      const std::size_t count = std::min<std::size_t>(bounds::leaf_capacity, n.end - first);
      double prefix[bounds::leaf_capacity], full[bounds::leaf_capacity];
      f.leaf(qs, first, count, prefix, full);
      for (std::size_t i = 0; i < count; ++i) {
        const std::uint32_t j = tree.point(first + i);
        // (A bound that is not a number bounds nothing: taken as 0, as within() keeps it.)
        const double bound = std::isnan(full[i]) ? 0.0 : full[i];
        if (j == query || prefix[i] > radius || bound > radius) continue;
        const kept_entry candidate{bound, j};
        if (kept.size() < limit) {
          kept.push_back(candidate);
          std::push_heap(kept.begin(), kept.end());
        } else if (candidate < kept.front()) {
          std::pop_heap(kept.begin(), kept.end());
          kept.back() = candidate;
          std::push_heap(kept.begin(), kept.end());
        }
      }
    }
  }
  out.assign(kept.begin(), kept.end());
  std::sort(out.begin(), out.end(), [](const kept_entry& a, const kept_entry& b) { return a.second < b.second; });
}

}  // namespace urbandict::similarity
