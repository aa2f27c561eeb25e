#pragma once
// Where structures are, for the spatial clusters (the paper's section 3.2): every structure's
// centroid in one plane of ground metres shared by the whole layer, its reach (farthest ray of
// its signature), and the adjacency graph: structures that touch or lie within a gap of each
// other (GEOS distance on the layer's geometries, through a GEOS STRtree).
#include <cstdint>
#include <vector>

#include "geom/geos.hpp"
#include "geom/metric_frame.hpp"
#include "geom/structures.hpp"
#include "similarity/signature.hpp"

namespace urbandict::dictionary {

struct site {
  double x = 0, y = 0;    // metres, azimuthal-equidistant about the layer's mean centroid
  double reach_m = 0;     // the farthest boundary point from the centroid (largest ray)
};

struct adjacency_edge {
  std::uint32_t a = 0, b = 0;  // indices into the structures, a < b
  double gap_m = 0;            // ground distance between their geometries (0: they touch)
};

// One site per structure (same order). Distances between sites are true to a few parts in 10^5
// across a city (the plane is azimuthal-equidistant about its centre).
// `centre` (longitude, latitude) is the plane's centre; null: the structures' mean centroid.
std::vector<site> layer_sites(const geom::metric_frame& frame, const std::vector<geom::structure>& structures,
                              const std::vector<similarity::signature>& signatures, const geom::point* centre = nullptr);

// Native units of the layer's CRS per ground metre at a structure: the square root of its native
// area over its ground area (1 where either is missing).
double native_per_metre(const geom::geos_context& geos, const geom::structure& s);

// Pairs of structures at most gap_m apart, sorted by (a, b). Native distances are turned into
// ground metres with each pair's mean scale (sqrt of ground area over native area), which is
// exact for conformal projections and within the anisotropy of degrees for geographic CRSs.
std::vector<adjacency_edge> adjacency(const geom::geos_context& geos, const std::vector<geom::structure>& structures, double gap_m);

// The spatial clusters as the queue grows them, grown alone. The queue's joins are a function
// of the sites and the adjacency alone, never of its merges: adjacent clusters are joined in
// the order of their joined radius (ties to the lower slots, a cluster's slot its lowest
// structure) while that radius is at most radius_max_m. So the clusters of a layer are these,
// whether the layer was built whole or in partitions whose sites and adjacency are put
// together. `sites` in structure order, `adjacency` indices into them.
struct grown_clusters {
  struct cluster {
    std::size_t structures = 0;
    double radius_m = 0;  // the farthest reach of a member from the mean of the members' sites
    double x = 0, y = 0;  // the mean of its members' sites
  };
  std::vector<std::int64_t> cluster_of;  // per structure, 1.. numbered by their lowest structure
  std::vector<cluster> clusters;         // cluster id - 1
  std::size_t joins = 0;
};
grown_clusters grow_clusters(const std::vector<site>& sites, const std::vector<adjacency_edge>& adjacency, double radius_max_m);

}  // namespace urbandict::dictionary
