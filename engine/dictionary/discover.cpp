#include "dictionary/discover.hpp"

#include <algorithm>
#include <stdexcept>

#include "dictionary/detail/queue.hpp"

namespace urbandict::dictionary {

// The stages (detail/): the queue of merges and joins (queue.cpp, pair_cache.cpp, on
// four_ary_heap.hpp), then the words' cover over the eps-graph (word_cover.hpp), which takes
// the families of the class tree (families.hpp) among its candidates.

discovery discover(const std::vector<similarity::prepared>& all, const std::vector<site>& sites,
                   const std::vector<adjacency_edge>& adjacency, const options& o, const progress& p) {
  if (sites.size() != all.size()) throw std::invalid_argument("one site per structure is needed");
  if (!(o.lambda >= 0 && o.lambda <= 1)) throw std::invalid_argument("lambda must be within [0, 1]");
  if (!(o.cluster_radius_max_m > 0)) throw std::invalid_argument("cluster_radius_max_m must be greater than 0");
  detail::queue_run run(all, sites, o, p);
  return run.run(adjacency);
}

std::vector<double> tree_levels(const std::vector<tree_node>& tree) {
  std::vector<double> level(tree.size());
  for (std::size_t i = 0; i < tree.size(); ++i) level[i] = tree[i].formed_at_error;
  // Children come before their parents, so each node has its whole subtree when it is reached.
  for (std::size_t i = 0; i < tree.size(); ++i)
    if (tree[i].parent > 0 && static_cast<std::size_t>(tree[i].parent) <= tree.size()) {
      double& up = level[static_cast<std::size_t>(tree[i].parent) - 1];
      up = std::max(up, level[i]);
    }
  return level;
}

std::optional<double> level_for_words(const std::vector<tree_node>& tree, const std::vector<double>& levels, std::size_t structures,
                                      std::size_t words) {
  // Each merge node kept is one class less, and the kept nodes at a level are those at or
  // below it, so the classes at level v are N - #{merge nodes of level <= v}.
  std::vector<double> merges(levels.begin() + static_cast<std::ptrdiff_t>(std::min(structures, tree.size())), levels.end());
  if (words >= structures) return 0.0;
  const std::size_t needed = structures - words;
  if (needed > merges.size()) return std::nullopt;
  std::nth_element(merges.begin(), merges.begin() + static_cast<std::ptrdiff_t>(needed - 1), merges.end());
  return merges[needed - 1];
}

discovery cut(const std::vector<similarity::prepared>& all, const std::vector<site>& sites, const std::vector<adjacency_edge>& adjacency,
              const std::vector<tree_node>& tree, const std::vector<step_record>& steps, const options& o, const progress& p) {
  if (sites.size() != all.size()) throw std::invalid_argument("one site per structure is needed");
  if (!(o.eps >= 0)) throw std::invalid_argument("eps must be at least 0");
  options replay = o;
  replay.retire = false;
  detail::queue_run run(all, sites, replay, p);
  return run.replay(adjacency, tree, steps);
}

}  // namespace urbandict::dictionary
