#pragma once
// The city's clusters in a build in partitions (run/partitioned_build.cpp). A build's clusters
// are a function of the sites and the adjacency alone (dictionary::grow_clusters), so the merge
// grows the city's from every partition's sites and adjacency plus the edges across the
// partitions' borders: those between structures of two partitions, found among the
// structures that come within the gap of another partition's extent. They are a build of the
// whole layer's clusters, up to where the sites' plane is centred. Internal to the build's run:
// nothing outside engine/run/ includes this.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "dictionary/sites.hpp"
#include "geom/geos.hpp"
#include "geom/structures.hpp"
#include "io/vector_source.hpp"

namespace urbandict::run::detail {

// The envelope of `structures`' geometries, in the layer's CRS (empty: min above max).
io::window extent_of(const geom::geos_context& geos, const std::vector<geom::structure>& structures);

class city_clusters {
public:
  // `extents`: per partition, the envelope of its structures; `structures` in the city.
  city_clusters(std::vector<io::window> extents, std::size_t structures, double gap_m, double radius_max_m);

  // Partition p's sites and adjacency (indices among its structures); `ids` its structures'
  // city ids (1..N). Each partition once, before grow().
  void add_partition(const std::vector<dictionary::site>& sites, const std::vector<dictionary::adjacency_edge>& adjacency,
                     const std::vector<std::int64_t>& ids);
  // Keeps partition p's structures (with their city ids) that come within the gap of another
  // partition's extent: only they can touch another partition's.
  void keep_border(std::uint32_t p, const std::vector<geom::structure>& structures, const geom::geos_context& geos);
  // The clusters grown, with the edges among the kept structures of different partitions.
  // Releases the kept structures.
  void grow(const geom::geos_context& geos);

  std::int64_t cluster_of(std::int64_t id) const { return m_grown.cluster_of[static_cast<std::size_t>(id - 1)]; }
  const dictionary::grown_clusters::cluster& cluster(std::int64_t cluster_id) const { return m_grown.clusters[static_cast<std::size_t>(cluster_id - 1)]; }
  std::size_t count() const { return m_grown.clusters.size(); }
  std::size_t border_structures() const { return m_border_count; }
  std::size_t border_edges() const { return m_border_edges; }

  // The convex hull of a cluster, made partition by partition: want_hull() for the clusters
  // that may become word sites, add_hulls() with each partition's structures (`structures[first..]`,
  // with their city ids), then hull() for the ones that did (WKB in the layer's CRS).
  void want_hull(std::int64_t cluster_id) { m_hulls[static_cast<std::size_t>(cluster_id - 1)].wanted = true; }
  void add_hulls(const std::vector<geom::structure>& structures, std::size_t first, const geom::geos_context& geos);
  std::vector<unsigned char> hull(std::int64_t cluster_id, const geom::geos_context& geos) const;

private:
  struct hull_parts {
    bool wanted = false;
    std::vector<std::vector<unsigned char>> parts;  // one per partition its structures are in
  };
  std::vector<io::window> m_extents;
  double m_gap_m, m_radius_max_m;
  std::vector<dictionary::site> m_sites;  // per city index (id - 1)
  std::vector<dictionary::adjacency_edge> m_edges;
  std::vector<geom::structure> m_border;  // geometry, area and city id only
  std::vector<std::uint32_t> m_border_partition;
  std::size_t m_border_count = 0, m_border_edges = 0;
  dictionary::grown_clusters m_grown;
  std::vector<hull_parts> m_hulls;
};

}  // namespace urbandict::run::detail
