#include "similarity/detail/kd_tree.hpp"

#include <algorithm>
#include <limits>
#include <numeric>

namespace urbandict::similarity::detail {
namespace {

constexpr std::size_t leaf_size = 8;

}  // namespace

kd_tree::kd_tree(const bounds& f) : m_f(f), m_dims(f.dims()) {
  m_order.resize(f.size());
  std::iota(m_order.begin(), m_order.end(), std::uint32_t{0});
  if (!m_order.empty()) build(0, m_order.size());
}

kd_tree::kd_tree(const bounds& f, std::vector<std::uint32_t> points) : m_f(f), m_dims(f.dims()), m_order(std::move(points)) {
  if (!m_order.empty()) build(0, m_order.size());
}

std::int32_t kd_tree::build(std::size_t begin, std::size_t end) {
  const auto id = static_cast<std::int32_t>(m_nodes.size());
  m_nodes.push_back({static_cast<std::uint32_t>(begin), static_cast<std::uint32_t>(end), -1, -1});
  m_lo.resize(m_nodes.size() * m_dims, std::numeric_limits<double>::infinity());
  m_hi.resize(m_nodes.size() * m_dims, -std::numeric_limits<double>::infinity());
  double* lo = &m_lo[static_cast<std::size_t>(id) * m_dims];
  double* hi = &m_hi[static_cast<std::size_t>(id) * m_dims];
  for (std::size_t i = begin; i < end; ++i) {
    const double* r = m_f.row(m_order[i]);
    for (std::size_t d = 0; d < m_dims; ++d) {
      lo[d] = std::min(lo[d], r[d]);
      hi[d] = std::max(hi[d], r[d]);
    }
  }
  if (end - begin <= leaf_size) return id;
  std::size_t widest = 0;
  for (std::size_t d = 1; d < m_dims; ++d)
    if (hi[d] - lo[d] > hi[widest] - lo[widest]) widest = d;
  if (!(hi[widest] > lo[widest])) return id;  // all equal: a leaf, however many
  const std::size_t middle = begin + (end - begin) / 2;
  std::nth_element(m_order.begin() + static_cast<std::ptrdiff_t>(begin), m_order.begin() + static_cast<std::ptrdiff_t>(middle),
                   m_order.begin() + static_cast<std::ptrdiff_t>(end), [&](std::uint32_t x, std::uint32_t y) {
                     const double vx = m_f.row(x)[widest], vy = m_f.row(y)[widest];
                     return vx < vy || (vx == vy && x < y);
                   });
  const std::int32_t left = build(begin, middle);
  const std::int32_t right = build(middle, end);
  m_nodes[static_cast<std::size_t>(id)].left = left;
  m_nodes[static_cast<std::size_t>(id)].right = right;
  return id;
}

}  // namespace urbandict::similarity::detail
