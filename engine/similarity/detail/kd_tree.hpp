#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include "similarity/batch.hpp"
#include "similarity/detail/spectral_bounds.hpp"

namespace urbandict::similarity::detail {

// A k-d tree of the feature vectors: cells split at the median of their widest coordinate.
class kd_tree {
public:
  explicit kd_tree(const bounds& f);
  // A tree of some of the structures only (`points`, before bounds::arrange()).
  kd_tree(const bounds& f, std::vector<std::uint32_t> points);

  struct node {
    std::uint32_t begin = 0, end = 0;
    std::int32_t left = -1, right = -1;
  };

  const std::vector<node>& nodes() const { return m_nodes; }
  std::uint32_t point(std::size_t i) const { return m_order[i]; }
  const std::vector<std::uint32_t>& order() const { return m_order; }

  // Squared Euclidean distance from a feature vector to a cell's box.
  double box_distance2(std::size_t n, const double* q) const {
    return squared_distance_to_box(q, &m_lo[n * m_dims], &m_hi[n * m_dims], m_dims);
  }

private:
  std::int32_t build(std::size_t begin, std::size_t end);

  const bounds& m_f;
  std::size_t m_dims;
  std::vector<std::uint32_t> m_order;
  std::vector<node> m_nodes;
  std::vector<double> m_lo, m_hi;
};

}  // namespace urbandict::similarity::detail
