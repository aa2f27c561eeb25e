#include "dictionary/sites.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

#include <GeographicLib/AzimuthalEquidistant.hpp>

#include "core/parallel.hpp"

namespace urbandict::dictionary {

std::vector<site> layer_sites(const geom::metric_frame& frame, const std::vector<geom::structure>& structures,
                              const std::vector<similarity::signature>& signatures, const geom::point* centre) {
  std::vector<site> out(structures.size());
  if (structures.empty()) return out;
  // The plane's centre: the mean of the centroids, the longitudes' as directions (a layer
  // across the antimeridian is centred there).
  geom::longitude_mean lon_mean;
  double lat0 = 0;
  for (const auto& s : structures) {
    lon_mean.add(s.origin_lonlat.x);
    lat0 += s.origin_lonlat.y;
  }
  const double lon0 = centre != nullptr ? centre->x : lon_mean.degrees();
  lat0 = centre != nullptr ? centre->y : lat0 / static_cast<double>(structures.size());
  const GeographicLib::AzimuthalEquidistant aeqd(frame.geodesic());
  for (std::size_t i = 0; i < structures.size(); ++i) {
    double azimuth = 0, scale = 0;
    aeqd.Forward(lat0, lon0, structures[i].origin_lonlat.y, structures[i].origin_lonlat.x, out[i].x, out[i].y, azimuth, scale);
    out[i].reach_m = signatures[i].max_radius;
  }
  return out;
}

std::vector<adjacency_edge> adjacency(const geom::geos_context& geos, const std::vector<geom::structure>& structures, double gap_m) {
  const GEOSContextHandle_t h = geos.handle();
  std::vector<adjacency_edge> edges;
  const std::size_t n = structures.size();
  if (n < 2) return edges;
  // Native units per ground metre, per structure.
  std::vector<double> native_per_metre(n, 1.0);
  for (std::size_t i = 0; i < n; ++i) {
    double native_area = 0;
    if (GEOSArea_r(h, structures[i].geometry.get(), &native_area) == 1 && native_area > 0 && structures[i].area_m2 > 0)
      native_per_metre[i] = std::sqrt(native_area / structures[i].area_m2);
  }
  GEOSSTRtree* tree = GEOSSTRtree_create_r(h, 10);
  std::vector<geom::geometry_ptr> envelopes;
  envelopes.reserve(n);
  std::vector<std::size_t> ids(n);
  for (std::size_t i = 0; i < n; ++i) {
    ids[i] = i;
    envelopes.push_back(geom::own(geos, GEOSEnvelope_r(h, structures[i].geometry.get())));
    GEOSSTRtree_insert_r(h, tree, envelopes.back().get(), &ids[i]);
  }
  // GEOS builds the tree on its first query, which must not race: one query here, then every
  // structure's own on every core, with a GEOS context per thread. Each structure's edges go to
  // its own slot and are joined in order, so the list does not depend on the threads.
  {
    std::vector<std::size_t> found;
    GEOSSTRtree_query_r(h, tree, envelopes[0].get(), [](void*, void*) {}, &found);
  }
  std::vector<std::vector<adjacency_edge>> edges_of(n);
  parallel_for_with(n, 0, progress(), [] { return std::make_unique<geom::geos_context>(); }, [&](const auto& own_geos, std::size_t i) {
    const GEOSContextHandle_t th = own_geos->handle();
    const GEOSGeometry* g = structures[i].geometry.get();
    // The search box: the envelope grown by the gap (in this structure's native units, with
    // room for a neighbour whose scale differs a little).
    const auto grown = geom::own(*own_geos, GEOSBuffer_r(th, envelopes[i].get(), 1.5 * gap_m * native_per_metre[i] + 1e-9, 1));
    std::vector<std::size_t> found;
    GEOSSTRtree_query_r(th, tree, grown ? grown.get() : envelopes[i].get(),
                        [](void* item, void* user) { static_cast<std::vector<std::size_t>*>(user)->push_back(*static_cast<std::size_t*>(item)); },
                        &found);
    std::sort(found.begin(), found.end());
    for (const std::size_t j : found) {
      if (j <= i) continue;
      double d = 0;
      if (GEOSDistance_r(th, g, structures[j].geometry.get(), &d) != 1) continue;
      const double metres = d / (0.5 * (native_per_metre[i] + native_per_metre[j]));
      if (metres <= gap_m) edges_of[i].push_back({static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j), metres});
    }
  }, 64);
  for (const auto& list : edges_of) edges.insert(edges.end(), list.begin(), list.end());
  GEOSSTRtree_destroy_r(h, tree);
  return edges;
}

}  // namespace urbandict::dictionary
