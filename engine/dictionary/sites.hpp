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

// Pairs of structures at most gap_m apart, sorted by (a, b). Native distances are turned into
// ground metres with each pair's mean scale (sqrt of ground area over native area), which is
// exact for conformal projections and within the anisotropy of degrees for geographic CRSs.
std::vector<adjacency_edge> adjacency(const geom::geos_context& geos, const std::vector<geom::structure>& structures, double gap_m);

}  // namespace urbandict::dictionary
