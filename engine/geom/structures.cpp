#include "geom/structures.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "geom/repair.hpp"
#include "geom/thread_context.hpp"

namespace urbandict::geom {
namespace {

// A feature that passed repair and measurement.
struct usable {
  std::int64_t fid = 0;
  const io::vector_feature* source = nullptr;  // as read, for the rejected layer
  geometry_ptr geometry;
  std::vector<lonlat_ring> rings;
  ground_measure measure;
  std::optional<double> height_m;
};

std::string figure(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

// One feature's outcome: usable, or why not.
struct verdict {
  std::optional<usable> kept;
  std::optional<rejected_feature> rejected;
  bool repaired = false;
};

// Repairs, places on the Earth and measures one feature, or records why it cannot be used.
verdict accept(const geos_context& geos, const metric_frame& frame, const io::vector_feature& f, const std::string& source,
               const assembly_options& options) {
  verdict v;
  auto reject = [&](std::string reason, std::string detail) {
    // A NaN or infinite ordinate never reaches a writer: GDAL would put it in the layer's
    // extent (SQL "max_y = Inf"), and no reader could draw it. Such a feature is listed
    // without its geometry; the detail and the source FID say which it was.
    const bool drawable = reason != "non_finite_coordinate";
    v.rejected = rejected_feature{source, f.fid, std::move(reason), std::move(detail), drawable ? f.wkb : std::vector<unsigned char>{}};
    return std::move(v);
  };
  if (!f.problem.empty()) return reject("transform_failed", f.problem);
  repair_result r = repair_polygonal(geos, f.wkb.data(), f.wkb.size());
  if (!r.geometry) return reject(r.reason, r.detail);
  usable u;
  u.fid = f.fid;
  u.source = &f;
  if (!frame.rings_lonlat(geos, r.geometry.get(), u.rings))
    return reject("transform_failed", "its coordinates are outside the domain of its CRS (they do not map to a longitude and latitude and back)");
  u.measure = measure(frame, u.rings);
  if (!(u.measure.area_m2 >= options.min_area_m2))
    return reject(u.measure.area_m2 > 0 ? "below_min_area" : "zero_area",
                  "ground area " + figure(u.measure.area_m2) + " m2 is below min_area_m2 = " + figure(options.min_area_m2));
  v.repaired = r.repaired;
  u.geometry = std::move(r.geometry);
  if (f.value && std::isfinite(*f.value) && *f.value >= 0) {
    // A height past any real building (the tallest is 828 m) is a broken value, not a tower:
    // 1e308 m or 2^63 floors would reach the 3D exports as inf and null z.
    const double height = *f.value * options.height_per_unit;
    if (!(height <= max_height_m))
      return reject("height_out_of_range", "height " + figure(height) + " m (field value " + figure(*f.value) + ") is above the plausible " +
                                               figure(max_height_m) + " m");
    u.height_m = height;
  }
  v.kept = std::move(u);
  return v;
}

// Every feature of a layer through accept(), on every core; the outcomes are gathered in the
// layer's order, so the result does not depend on the threads.
std::vector<usable> accept_all(const geos_context& geos, const metric_frame& frame, const io::vector_layer& layer, const std::string& source,
                               const assembly_options& options, assembly& out, std::int64_t& repaired, const progress& progress) {
  thread_contexts pool(frame);
  std::vector<verdict> verdicts(layer.features.size());
  parallel_for_with(verdicts.size(), 0, progress, [&] { return pool.make(); },
                    [&](thread_context* w, std::size_t i) { verdicts[i] = accept(w->geos, w->frame, layer.features[i], source, options); });
  std::vector<usable> list;
  list.reserve(verdicts.size());
  for (auto& v : verdicts) {
    if (v.rejected && options.owns(source, v.rejected->fid)) out.rejected.push_back(std::move(*v.rejected));
    if (!v.kept) continue;
    if (v.repaired && options.owns(source, v.kept->fid)) ++repaired;
    v.kept->geometry = adopt(geos, std::move(v.kept->geometry));
    list.push_back(std::move(*v.kept));
  }
  return list;
}

// A feature whose geometry is byte for byte that of an earlier one (a layer loaded twice, a
// copy pasted back) would count twice as a structure: the first is kept, the others rejected.
// Sorting (hash, position) pairs costs 16 bytes a feature, not a second copy of the geometries.
void reject_duplicates(std::vector<usable>& list, const std::string& source, const assembly_options& options, assembly& out) {
  std::vector<std::pair<std::size_t, std::size_t>> keyed(list.size());
  for (std::size_t i = 0; i < list.size(); ++i) {
    const auto& wkb = list[i].source->wkb;
    keyed[i] = {std::hash<std::string_view>{}(std::string_view(reinterpret_cast<const char*>(wkb.data()), wkb.size())), i};
  }
  std::sort(keyed.begin(), keyed.end());
  std::vector<bool> duplicate(list.size(), false);
  for (std::size_t a = 0; a < keyed.size(); ++a) {
    if (duplicate[keyed[a].second]) continue;
    for (std::size_t b = a + 1; b < keyed.size() && keyed[b].first == keyed[a].first; ++b) {
      const usable& kept = list[keyed[a].second];
      const usable& copy = list[keyed[b].second];
      if (duplicate[keyed[b].second] || copy.source->wkb != kept.source->wkb) continue;
      duplicate[keyed[b].second] = true;
      if (options.owns(source, copy.fid))
        out.rejected.push_back(rejected_feature{source, copy.fid, "duplicate_geometry",
                                              "the same geometry as " + source + " feature " + std::to_string(kept.fid) + ", which is kept",
                                              copy.source->wkb});
    }
  }
  std::size_t kept = 0;
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (duplicate[i]) continue;
    if (i != kept) list[kept] = std::move(list[i]);  // a vector moved onto itself is left empty
    ++kept;
  }
  list.resize(kept);
}

struct union_find {
  std::vector<std::size_t> parent;
  explicit union_find(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  std::size_t find(std::size_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  }
  // The lower index stays the root, so the outcome does not depend on the order of joins.
  void join(std::size_t a, std::size_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

double area_of(const geos_context& geos, const GEOSGeometry* g) {
  double a = 0;
  GEOSArea_r(geos.handle(), g, &a);
  return a;
}

// Local frame, scale factor and measures of a finished structure.
void place(const geos_context& geos, const metric_frame& frame, structure& s, const std::vector<lonlat_ring>& rings,
           const ground_measure& m) {
  geometry_ptr centroid = own(geos, GEOSGetCentroid_r(geos.handle(), s.geometry.get()));
  double cx = 0, cy = 0;
  GEOSGeomGetX_r(geos.handle(), centroid.get(), &cx);
  GEOSGeomGetY_r(geos.handle(), centroid.get(), &cy);
  s.origin_lonlat = frame.to_lonlat(cx, cy);
  // The projection's linear scale over the structure, measured rather than modelled: projected
  // area (in metres of the CRS's unit) against geodesic area. PROJ's proj_factors gives the
  // same at a point but, given a CRS, rebuilds its operation from proj.db on every call
  // (about 17 ms each here), which a city of parcels cannot afford.
  if (!frame.geographic() && m.area_m2 > 0) {
    const double projected_m2 = area_of(geos, s.geometry.get()) * frame.unit_to_metre() * frame.unit_to_metre();
    s.scale_factor = std::sqrt(projected_m2 / m.area_m2);
  }
  s.area_m2 = m.area_m2;
  s.perimeter_m = m.perimeter_m;
  s.shape = to_local(frame, rings, s.origin_lonlat.x, s.origin_lonlat.y);
}

void add_building(structure& s, const usable& b, const metric_frame& frame) {
  s.building_fids.push_back(b.fid);
  s.building_area_m2 += b.measure.area_m2;
  s.building_shapes.push_back(to_local(frame, b.rings, s.origin_lonlat.x, s.origin_lonlat.y));
}

void summarise_heights(structure& s, const std::vector<const usable*>& members) {
  double weighted = 0, weight = 0;
  for (const usable* b : members) {
    if (!b->height_m) continue;
    weighted += *b->height_m * b->measure.area_m2;
    weight += b->measure.area_m2;
    s.max_height_m = std::max(s.max_height_m.value_or(0.0), *b->height_m);
  }
  if (weight > 0) s.height_m = weighted / weight;
}

geometry_ptr as_multipolygon(const geos_context& geos, geometry_ptr g) {
  if (GEOSGeomTypeId_r(geos.handle(), g.get()) == GEOS_MULTIPOLYGON) return g;
  GEOSGeometry* parts[1] = {g.release()};
  return own(geos, GEOSGeom_createCollection_r(geos.handle(), GEOS_MULTIPOLYGON, parts, 1));
}

}  // namespace

assembly assemble(const geos_context& geos, const metric_frame& frame, const io::vector_layer* parcels,
                  const io::vector_layer* buildings, const assembly_options& options, const progress& progress) {
  if (parcels == nullptr && buildings == nullptr) throw error(status::bad_request, "neither parcels nor buildings were given");
  assembly out;
  const auto h = geos.handle();
  // Per structure, in out.structures' order: what it is placed and measured from.
  struct footing {
    const usable* alone = nullptr;  // its one feature's rings and measure; null: a joined parcel, measured anew
    std::vector<const usable*> buildings;
  };
  std::vector<footing> footings;

  // Both outlive the loops below: the structures are placed from their rings afterwards.
  std::vector<usable> building_list, parcel_list;
  if (buildings != nullptr) {
    building_list = accept_all(geos, frame, *buildings, "buildings", options, out, out.buildings_repaired, progress);
    reject_duplicates(building_list, "buildings", options, out);
    out.heights_with_value = out.heights_missing = 0;
    for (const auto& b : building_list)
      if (options.owns("buildings", b.fid)) {
        (b.height_m ? out.heights_with_value : out.heights_missing) += 1;
        ++out.buildings_accepted;
      }
  }
  if (buildings != nullptr) progress.report(0.3, "repaired buildings");

  if (parcels == nullptr) {
    // Each building is its own structure, centred on itself.
    for (auto& b : building_list) {
      structure s;
      s.source = "buildings";
      s.source_fid = b.fid;
      s.geometry = as_multipolygon(geos, own(geos, GEOSGeom_clone_r(h, b.geometry.get())));
      out.structures.push_back(std::move(s));
      footings.push_back({&b, {&b}});
    }
  } else {
    parcel_list = accept_all(geos, frame, *parcels, "parcels", options, out, out.parcels_repaired, progress);
    reject_duplicates(parcel_list, "parcels", options, out);
    out.parcels_accepted = std::count_if(parcel_list.begin(), parcel_list.end(), [&](const usable& u) { return options.owns("parcels", u.fid); });
    progress.report(0.6, "repaired parcels");

    // Each building goes to the parcel holding most of its area; every parcel holding at
    // least building_share_min of it is joined into the same structure.
    GEOSSTRtree* tree = GEOSSTRtree_create_r(h, 10);
    std::vector<std::size_t> ids(parcel_list.size());
    std::iota(ids.begin(), ids.end(), 0);
    for (std::size_t i = 0; i < parcel_list.size(); ++i) GEOSSTRtree_insert_r(h, tree, parcel_list[i].geometry.get(), &ids[i]);
    union_find joined(parcel_list.size());
    std::vector<std::optional<std::size_t>> home(building_list.size());
    for (std::size_t b = 0; b < building_list.size(); ++b) {
      std::vector<std::size_t> candidates;
      GEOSSTRtree_query_r(h, tree, building_list[b].geometry.get(),
                          [](void* item, void* found) { static_cast<std::vector<std::size_t>*>(found)->push_back(*static_cast<std::size_t*>(item)); },
                          &candidates);
      std::sort(candidates.begin(), candidates.end());
      const double building_area = area_of(geos, building_list[b].geometry.get());
      const GEOSPreparedGeometry* prepared = GEOSPrepare_r(h, building_list[b].geometry.get());
      double best = 0;
      std::vector<std::pair<std::size_t, double>> shares;
      for (std::size_t p : candidates) {
        if (GEOSPreparedIntersects_r(h, prepared, parcel_list[p].geometry.get()) != 1) continue;
        geometry_ptr overlap = own(geos, GEOSIntersection_r(h, building_list[b].geometry.get(), parcel_list[p].geometry.get()));
        const double share = overlap ? area_of(geos, overlap.get()) / building_area : 0.0;
        if (share <= 0) continue;
        shares.emplace_back(p, share);
        if (share > best) {  // strictly greater: ties keep the lower FID
          best = share;
          home[b] = p;
        }
      }
      GEOSPreparedGeom_destroy_r(h, prepared);
      if (!home[b]) {
        if (options.owns("buildings", building_list[b].fid)) {
          out.rejected.push_back(rejected_feature{"buildings", building_list[b].fid, "building_on_no_parcel",
                                                  "the building overlaps no accepted parcel", building_list[b].source->wkb});
          ++out.buildings_on_no_parcel;
        }
        continue;
      }
      for (const auto& [p, share] : shares)
        if (share >= options.building_share_min) joined.join(*home[b], p);
      if (b % 1024 == 0) progress.report(0.6 + 0.2 * static_cast<double>(b) / static_cast<double>(building_list.size()), "assigning buildings");
    }
    GEOSSTRtree_destroy_r(h, tree);
    out.buildings_accepted -= out.buildings_on_no_parcel;  // accepted = on a structure

    // Components in the order of their lowest parcel (the root keeps the lowest index).
    std::map<std::size_t, std::vector<std::size_t>> components;
    for (std::size_t p = 0; p < parcel_list.size(); ++p) components[joined.find(p)].push_back(p);
    std::map<std::size_t, std::vector<std::size_t>> buildings_of;
    for (std::size_t b = 0; b < building_list.size(); ++b)
      if (home[b]) buildings_of[joined.find(*home[b])].push_back(b);

    for (auto& [root, members] : components) {
      structure s;
      s.source = "parcels";
      for (std::size_t p : members) s.parcel_fids.push_back(parcel_list[p].fid);
      std::sort(s.parcel_fids.begin(), s.parcel_fids.end());
      s.source_fid = s.parcel_fids.front();
      if (members.size() == 1) {
        s.geometry = own(geos, GEOSGeom_clone_r(h, parcel_list[root].geometry.get()));
      } else {
        std::vector<GEOSGeometry*> parts;
        for (std::size_t p : members) parts.push_back(GEOSGeom_clone_r(h, parcel_list[p].geometry.get()));
        geometry_ptr collection = own(geos, GEOSGeom_createCollection_r(h, GEOS_GEOMETRYCOLLECTION, parts.data(), static_cast<unsigned>(parts.size())));
        geometry_ptr merged = own(geos, GEOSUnaryUnion_r(h, collection.get()));
        // The parcels are the user's: a union GEOS cannot form is theirs to see, not a bug.
        if (!merged) throw error(status::input_invalid, "GEOS could not join parcels " + std::to_string(s.source_fid) + "...: " + geos.last_error());
        s.geometry = as_multipolygon(geos, std::move(merged));
      }
      footing f{members.size() == 1 ? &parcel_list[root] : nullptr, {}};
      auto& assigned = buildings_of[root];
      std::sort(assigned.begin(), assigned.end(), [&](std::size_t a, std::size_t b) { return building_list[a].fid < building_list[b].fid; });
      for (std::size_t b : assigned) f.buildings.push_back(&building_list[b]);
      out.structures.push_back(std::move(s));
      footings.push_back(std::move(f));
      progress.check();
    }
  }

  if (options.owned) {
    // The margin's structures are its owners' to make.
    std::size_t kept = 0;
    for (std::size_t i = 0; i < out.structures.size(); ++i) {
      if (!options.owns(out.structures[i].source, out.structures[i].source_fid)) continue;
      if (i != kept) {
        out.structures[kept] = std::move(out.structures[i]);
        footings[kept] = std::move(footings[i]);
      }
      ++kept;
    }
    out.structures.resize(kept);
    footings.resize(kept);
  }

  // Each structure's frame, measures and local shapes, on every core: the geodesic area and
  // the azimuthal-equidistant shapes are most of the assembly's time.
  {
    thread_contexts pool(frame);
    parallel_for_with(out.structures.size(), 0, progress, [&] { return pool.make(); }, [&](thread_context* w, std::size_t i) {
      structure& s = out.structures[i];
      const footing& f = footings[i];
      if (f.alone != nullptr) {
        place(w->geos, w->frame, s, f.alone->rings, f.alone->measure);
      } else {
        std::vector<lonlat_ring> rings;
        w->frame.rings_lonlat(w->geos, s.geometry.get(), rings);
        place(w->geos, w->frame, s, rings, measure(w->frame, rings));
      }
      for (const usable* b : f.buildings) add_building(s, *b, w->frame);
      summarise_heights(s, f.buildings);
    });
  }

  std::stable_sort(out.structures.begin(), out.structures.end(), [](const structure& a, const structure& b) { return a.source_fid < b.source_fid; });
  for (std::size_t i = 0; i < out.structures.size(); ++i) out.structures[i].id = static_cast<std::int64_t>(i) + 1;
  std::stable_sort(out.rejected.begin(), out.rejected.end(), rejected_before);
  progress.report(1.0, "built structures");
  return out;
}

std::optional<structure> structure_from(const geos_context& geos, const metric_frame& frame, geometry_ptr geometry,
                                        const std::vector<const GEOSGeometry*>& buildings) {
  structure s;
  s.geometry = as_multipolygon(geos, std::move(geometry));
  std::vector<lonlat_ring> rings;
  if (!s.geometry || !frame.rings_lonlat(geos, s.geometry.get(), rings)) return std::nullopt;
  place(geos, frame, s, rings, measure(frame, rings));
  for (const GEOSGeometry* b : buildings) {
    std::vector<lonlat_ring> building_rings;
    if (!frame.rings_lonlat(geos, b, building_rings)) return std::nullopt;
    s.building_area_m2 += measure(frame, building_rings).area_m2;
    s.building_shapes.push_back(to_local(frame, building_rings, s.origin_lonlat.x, s.origin_lonlat.y));
  }
  return s;
}

std::vector<double> layer_axis_turns(const metric_frame& frame, const std::vector<structure>& structures, const progress& progress) {
  std::vector<double> turns(structures.size());
  thread_contexts pool(frame);
  parallel_for_with(structures.size(), 0, progress, [&] { return pool.make(); }, [&](thread_context* w, std::size_t s) {
    turns[s] = layer_axis_turn(w->frame, structures[s].origin_lonlat.x, structures[s].origin_lonlat.y);
  }, 256);
  return turns;
}

void stow_geometries(const geos_context& geos, std::vector<structure>& structures) {
  for (structure& s : structures) {
    if (!s.geometry) continue;
    s.stowed_wkb = to_wkb(geos, s.geometry.get());
    s.geometry.reset();
  }
}

std::vector<unsigned char> geometry_wkb(const geos_context& geos, const structure& s) {
  return s.geometry ? to_wkb(geos, s.geometry.get()) : s.stowed_wkb;
}

const GEOSGeometry* geometry_of(const geos_context& geos, const structure& s, geometry_ptr& parsed) {
  if (s.geometry) return s.geometry.get();
  if (s.stowed_wkb.empty()) return nullptr;
  parsed = from_wkb(geos, s.stowed_wkb.data(), s.stowed_wkb.size());
  if (!parsed) throw std::runtime_error("structure " + std::to_string(s.id) + ": its stowed geometry does not parse");
  return parsed.get();
}

geometry_ptr geometry_copy(const geos_context& geos, const structure& s) {
  if (s.geometry) return own(geos, GEOSGeom_clone_r(geos.handle(), s.geometry.get()));
  geometry_ptr parsed;
  geometry_of(geos, s, parsed);
  return parsed;
}

}  // namespace urbandict::geom
