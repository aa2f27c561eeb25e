#include "dictionary/sites.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <memory>
#include <queue>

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

double native_per_metre(const geom::geos_context& geos, const geom::structure& s) {
  double native_area = 0;
  geom::geometry_ptr parsed;
  const GEOSGeometry* g = geom::geometry_of(geos, s, parsed);
  if (g != nullptr && GEOSArea_r(geos.handle(), g, &native_area) == 1 && native_area > 0 && s.area_m2 > 0) return std::sqrt(native_area / s.area_m2);
  return 1.0;
}

std::vector<adjacency_edge> adjacency(const geom::geos_context& geos, const std::vector<geom::structure>& structures, double gap_m) {
  const GEOSContextHandle_t h = geos.handle();
  std::vector<adjacency_edge> edges;
  const std::size_t n = structures.size();
  if (n < 2) return edges;
  // Native units per ground metre, per structure.
  std::vector<double> native_per_metre(n);
  for (std::size_t i = 0; i < n; ++i) native_per_metre[i] = dictionary::native_per_metre(geos, structures[i]);
  GEOSSTRtree* tree = GEOSSTRtree_create_r(h, 10);
  std::vector<geom::geometry_ptr> envelopes;
  envelopes.reserve(n);
  std::vector<std::size_t> ids(n);
  for (std::size_t i = 0; i < n; ++i) {
    // Adjacency is made before the geometry is stowed (geom::stow_geometries), on GEOS's own.
    if (!structures[i].geometry) throw std::logic_error("adjacency: structure " + std::to_string(structures[i].id) + " holds no GEOS geometry");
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

grown_clusters grow_clusters(const std::vector<site>& sites, const std::vector<adjacency_edge>& adjacency, double radius_max_m) {
  const std::size_t n = sites.size();
  struct slot {
    std::vector<std::uint32_t> members, neighbours;
    double sx = 0, sy = 0;
    std::uint32_t stamp = 0;
    bool live = true;
  };
  struct join {
    double key;
    std::uint32_t a, b, va, vb;
  };
  // Smallest key first, then the lower slots: the queue's order among its joins.
  const auto later = [](const join& x, const join& y) {
    if (x.key != y.key) return x.key > y.key;
    if (x.a != y.a) return x.a > y.a;
    return x.b > y.b;
  };
  std::vector<slot> slots(n);
  std::vector<std::uint32_t> parent(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    slots[i].members = {i};
    slots[i].sx = sites[i].x;
    slots[i].sy = sites[i].y;
    parent[i] = i;
  }
  const auto find = [&](std::uint32_t s) {
    while (parent[s] != s) s = parent[s] = parent[parent[s]];
    return s;
  };
  // The farthest reach of the members of `parts` from the mean of their sites.
  const auto radius_of = [&](std::initializer_list<const slot*> parts) {
    double count = 0, sx = 0, sy = 0;
    for (const slot* k : parts) {
      count += static_cast<double>(k->members.size());
      sx += k->sx;
      sy += k->sy;
    }
    const double cx = sx / count, cy = sy / count;
    double radius = 0;
    for (const slot* k : parts)
      for (const std::uint32_t m : k->members) radius = std::max(radius, std::hypot(sites[m].x - cx, sites[m].y - cy) + sites[m].reach_m);
    return radius;
  };
  std::priority_queue<join, std::vector<join>, decltype(later)> queue(later);
  const auto offer = [&](std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a > b) std::swap(a, b);
    const double radius = radius_of({&slots[a], &slots[b]});
    if (!(radius <= radius_max_m)) return;
    queue.push({radius / radius_max_m, a, b, slots[a].stamp, slots[b].stamp});
  };
  for (const auto& e : adjacency) {
    if (e.a >= n || e.b >= n || e.a == e.b) continue;
    slots[e.a].neighbours.push_back(e.b);
    slots[e.b].neighbours.push_back(e.a);
    offer(e.a, e.b);
  }
  grown_clusters out;
  while (!queue.empty()) {
    const join j = queue.top();
    queue.pop();
    slot &A = slots[j.a], &B = slots[j.b];
    if (!A.live || !B.live || A.stamp != j.va || B.stamp != j.vb) continue;
    A.members.insert(A.members.end(), B.members.begin(), B.members.end());
    std::sort(A.members.begin(), A.members.end());
    A.sx += B.sx;
    A.sy += B.sy;
    ++A.stamp;
    A.neighbours.insert(A.neighbours.end(), B.neighbours.begin(), B.neighbours.end());
    B.live = false;
    std::vector<std::uint32_t>().swap(B.members);
    std::vector<std::uint32_t>().swap(B.neighbours);
    parent[j.b] = j.a;
    ++out.joins;
    // As the queue offers them: each neighbour slot once, as it resolves now, ascending.
    std::vector<std::uint32_t>& nb = A.neighbours;
    for (auto& x : nb) x = find(x);
    std::sort(nb.begin(), nb.end());
    nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
    nb.erase(std::remove(nb.begin(), nb.end(), j.a), nb.end());
    for (const std::uint32_t x : nb) offer(j.a, x);
  }
  std::vector<std::int64_t> id_of_slot(n, 0);
  out.cluster_of.resize(n);
  for (std::uint32_t s = 0; s < n; ++s) {
    const std::uint32_t c = find(s);
    if (id_of_slot[c] == 0) {
      id_of_slot[c] = static_cast<std::int64_t>(out.clusters.size()) + 1;
      const slot& k = slots[c];
      const double count = static_cast<double>(k.members.size());
      out.clusters.push_back({k.members.size(), radius_of({&k}), k.sx / count, k.sy / count});
    }
    out.cluster_of[s] = id_of_slot[c];
  }
  return out;
}

}  // namespace urbandict::dictionary
