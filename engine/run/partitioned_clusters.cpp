#include "run/detail/partitioned_clusters.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
#include <utility>

namespace urbandict::run::detail {
namespace {

struct box {
  double min_x = 0, min_y = 0, max_x = 0, max_y = 0;
};

std::optional<box> envelope_of(GEOSContextHandle_t h, const GEOSGeometry* g) {
  box b;
  if (g == nullptr || GEOSisEmpty_r(h, g) != 0) return std::nullopt;
  if (GEOSGeom_getXMin_r(h, g, &b.min_x) != 1 || GEOSGeom_getYMin_r(h, g, &b.min_y) != 1 || GEOSGeom_getXMax_r(h, g, &b.max_x) != 1 ||
      GEOSGeom_getYMax_r(h, g, &b.max_y) != 1)
    return std::nullopt;
  return b;
}

}  // namespace

io::window extent_of(const geom::geos_context& geos, const std::vector<geom::structure>& structures) {
  const double inf = std::numeric_limits<double>::infinity();
  io::window out{inf, inf, -inf, -inf};
  for (const auto& s : structures) {
    geom::geometry_ptr parsed;
    if (const auto b = envelope_of(geos.handle(), geom::geometry_of(geos, s, parsed))) {
      out.min_x = std::min(out.min_x, b->min_x);
      out.min_y = std::min(out.min_y, b->min_y);
      out.max_x = std::max(out.max_x, b->max_x);
      out.max_y = std::max(out.max_y, b->max_y);
    }
  }
  return out;
}

city_clusters::city_clusters(std::vector<io::window> extents, std::size_t structures, double gap_m, double radius_max_m)
    : m_extents(std::move(extents)), m_gap_m(gap_m), m_radius_max_m(radius_max_m) {
  m_sites.resize(structures);
}

void city_clusters::add_partition(const std::vector<dictionary::site>& sites, const std::vector<dictionary::adjacency_edge>& adjacency,
                                  const std::vector<std::int64_t>& ids) {
  if (sites.size() != ids.size()) throw std::logic_error("city_clusters: one site per structure");
  for (std::size_t i = 0; i < sites.size(); ++i) m_sites.at(static_cast<std::size_t>(ids[i] - 1)) = sites[i];
  for (const auto& e : adjacency) {
    auto a = static_cast<std::uint32_t>(ids.at(e.a) - 1), b = static_cast<std::uint32_t>(ids.at(e.b) - 1);
    if (a > b) std::swap(a, b);
    m_edges.push_back({a, b, e.gap_m});
  }
}

void city_clusters::keep_border(std::uint32_t p, const std::vector<geom::structure>& structures, const geom::geos_context& geos) {
  const GEOSContextHandle_t h = geos.handle();
  for (const geom::structure& s : structures) {
    geom::geometry_ptr parsed;
    const auto b = envelope_of(h, geom::geometry_of(geos, s, parsed));
    if (!b) continue;
    // Twice the gap in this structure's units: dictionary::adjacency looks 1.5 times as far,
    // for a neighbour whose scale differs a little.
    const double grow = 2 * m_gap_m * dictionary::native_per_metre(geos, s) + 1e-9;
    bool near_another = false;
    for (std::uint32_t q = 0; q < m_extents.size() && !near_another; ++q) {
      if (q == p) continue;
      const io::window& w = m_extents[q];
      near_another = b->min_x - grow <= w.max_x && b->max_x + grow >= w.min_x && b->min_y - grow <= w.max_y && b->max_y + grow >= w.min_y;
    }
    if (!near_another) continue;
    geom::structure kept;
    kept.id = s.id;
    kept.area_m2 = s.area_m2;
    kept.geometry = parsed ? std::move(parsed) : geom::geometry_copy(geos, s);
    m_border.push_back(std::move(kept));
    m_border_partition.push_back(p);
  }
}

void city_clusters::grow(const geom::geos_context& geos) {
  m_border_count = m_border.size();
  for (const auto& e : dictionary::adjacency(geos, m_border, m_gap_m)) {
    if (m_border_partition[e.a] == m_border_partition[e.b]) continue;  // the partition's own adjacency has it
    auto a = static_cast<std::uint32_t>(m_border[e.a].id - 1), b = static_cast<std::uint32_t>(m_border[e.b].id - 1);
    if (a > b) std::swap(a, b);
    m_edges.push_back({a, b, e.gap_m});
    ++m_border_edges;
  }
  std::vector<geom::structure>().swap(m_border);
  std::vector<std::uint32_t>().swap(m_border_partition);
  std::sort(m_edges.begin(), m_edges.end(), [](const auto& x, const auto& y) { return x.a < y.a || (x.a == y.a && x.b < y.b); });
  m_grown = dictionary::grow_clusters(m_sites, m_edges, m_radius_max_m);
  std::vector<dictionary::adjacency_edge>().swap(m_edges);
  std::vector<dictionary::site>().swap(m_sites);
  m_hulls.assign(m_grown.clusters.size(), {});
}

void city_clusters::add_hulls(const std::vector<geom::structure>& structures, std::size_t first, const geom::geos_context& geos) {
  std::map<std::int64_t, std::vector<GEOSGeometry*>> parts;
  for (std::size_t i = first; i < structures.size(); ++i) {
    const std::int64_t c = cluster_of(structures[i].id);
    if (m_hulls[static_cast<std::size_t>(c - 1)].wanted) parts[c].push_back(geom::geometry_copy(geos, structures[i]).release());
  }
  for (auto& [c, geometries] : parts) {
    std::vector<unsigned char> hull = geom::convex_hull_wkb(geos, std::move(geometries));
    if (!hull.empty()) m_hulls[static_cast<std::size_t>(c - 1)].parts.push_back(std::move(hull));
  }
}

std::vector<unsigned char> city_clusters::hull(std::int64_t cluster_id, const geom::geos_context& geos) const {
  const auto& parts = m_hulls[static_cast<std::size_t>(cluster_id - 1)].parts;
  if (parts.empty()) return {};
  if (parts.size() == 1) return parts[0];
  // Across a border: the hull of the partitions' hulls is the hull of all its structures.
  std::vector<GEOSGeometry*> geometries;
  for (const auto& wkb : parts)
    if (auto g = geom::from_wkb(geos, wkb.data(), wkb.size())) geometries.push_back(g.release());
  return geom::convex_hull_wkb(geos, std::move(geometries));
}

}  // namespace urbandict::run::detail
