#pragma once
// The candidates within reach of a structure, from the bounds and k-d tree of the exact
// nearest-neighbour method (neighbours.hpp).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "similarity/align.hpp"

namespace urbandict::similarity {

// Every candidate that may lie within a distance of a structure, from the same bounds and tree
// as the exact method: the candidates are `among` (indices into `all`), and within(q, r) gives
// those whose lower bound of compare(all[q], all[c]).distance is within r, ascending, q left
// out. Every candidate whose distance is within r is among them; compare() decides which are.
// `all` must outlive the index. within() may be called from several threads at once.
class candidate_index {
public:
  candidate_index(const std::vector<prepared>& all, const std::vector<std::uint32_t>& among, const compare_options& options);
  ~candidate_index();
  candidate_index(const candidate_index&) = delete;
  candidate_index& operator=(const candidate_index&) = delete;
  void within(std::size_t query, double radius, std::vector<std::uint32_t>& out) const;
  // The same, but of those only the `limit` whose bounds are least (ties to the lower index):
  // where shapes crowd, a structure's nearest candidates stand for the rest.
  void nearest_within(std::size_t query, double radius, std::size_t limit, std::vector<std::uint32_t>& out) const;
  // The same with each candidate's bound beside it, {bound, candidate} ascending by candidate:
  // a pair's bound is its own two structures', so the `limit` least over several indices of
  // one query are the `limit` least of their answers taken together.
  void nearest_within(std::size_t query, double radius, std::size_t limit, std::vector<std::pair<double, std::uint32_t>>& out) const;

private:
  struct impl;
  std::unique_ptr<impl> m;
};

}  // namespace urbandict::similarity
