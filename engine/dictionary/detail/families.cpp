#include "dictionary/detail/families.hpp"

#include "dictionary/detail/queue.hpp"

namespace urbandict::dictionary::detail {

family_cut cut_families(const std::vector<dictionary::tree_node>& tree, std::size_t structures, double within) {
  const std::vector<double> level = tree_levels(tree);
  // Parents come after their children, so walking the tree backwards reaches a parent first.
  std::vector<std::uint32_t> top(tree.size(), none);
  for (std::size_t i = tree.size(); i-- > 0;) {
    if (!(level[i] <= within)) continue;
    const std::int64_t parent = tree[i].parent;
    const bool parent_within = parent > 0 && top[static_cast<std::size_t>(parent) - 1] != none;
    top[i] = parent_within ? top[static_cast<std::size_t>(parent) - 1] : static_cast<std::uint32_t>(i);
  }
  family_cut out;
  std::vector<std::uint32_t> index(tree.size(), none);
  for (std::uint32_t s = 0; s < structures; ++s) {
    const std::uint32_t node = top[s];  // a leaf is within any level: it formed at 0
    if (index[node] == none) {
      index[node] = static_cast<std::uint32_t>(out.members.size());
      out.representatives.push_back(static_cast<std::uint32_t>(tree[node].representative));
      out.members.emplace_back();
    }
    out.members[index[node]].push_back(s);
  }
  return out;
}

}  // namespace urbandict::dictionary::detail
