// The reconstructed city: each word laid onto each of its structures, fitted and taken back
// into the layer's CRS, and the instances' and their buildings' rows.
#include <cmath>
#include <optional>
#include <string>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "geom/thread_context.hpp"
#include "run/detail/dictionary_stages.hpp"
#include "run/rows.hpp"

namespace urbandict::run::detail {
namespace {

// The planar centroid of a geometry in the layer's own coordinates (what a GIS shows).
geom::point native_centroid(const geom::geos_context& geos, const GEOSGeometry* g) {
  geom::point p{NAN, NAN};
  const auto c = geom::own(geos, GEOSGetCentroid_r(geos.handle(), g));
  if (c) {
    GEOSGeomGetX_r(geos.handle(), c.get(), &p.x);
    GEOSGeomGetY_r(geos.handle(), c.get(), &p.y);
  }
  return p;
}

// The structure's geometry's WKB size, stowed or not.
std::size_t geometry_bytes(const geom::geos_context& geos, const geom::structure& s) {
  if (!s.geometry) return s.stowed_wkb.size();
  return geom::to_wkb(geos, s.geometry.get()).size();
}

geom::point native_centroid(const geom::geos_context& geos, const geom::structure& s) {
  geom::geometry_ptr parsed;
  const GEOSGeometry* g = geom::geometry_of(geos, s, parsed);
  return g == nullptr ? geom::point{NAN, NAN} : native_centroid(geos, g);
}

}  // namespace

std::vector<instance_shapes> reconstruct_instances(const geom::assembly& built, const geom::metric_frame& frame, const dictionary_layer& layer,
                                                   const dictionary::discovery& d, const progress& progress, std::size_t first, std::size_t last) {
  const auto& structures = built.structures;
  const auto& sigs = layer.sigs;
  // Per instance, on every core (a GEOS and PROJ context per thread): the fit (GEOS overlays,
  // the costly part), its geometry and its word's buildings taken back into the layer's CRS
  // through PROJ.
  std::vector<instance_shapes> shapes(last - first);
  geom::thread_contexts pool(frame);
  parallel_for_with(last - first, 0, progress, [&] { return pool.make(); }, [&](geom::thread_context* w, std::size_t i) {
    const std::size_t s = first + i;
    const auto& inst = d.instances[s];
    const std::size_t r = d.words[inst.word].representative;
    const reconstruct::placement at{sigs[r].centroid, sigs[s].centroid, inst.alignment.rotation_deg, inst.alignment.mirrored};
    const auto placed = reconstruct::place(structures[r].shape, at);
    instance_shapes& out = shapes[i];
    out.fit = reconstruct::measure_fit(w->geos, structures[s].shape, placed);
    out.wkb = reconstruct::layer_wkb(w->geos, w->frame, placed, structures[s].origin_lonlat);
    // An instance placed beyond where the layer's CRS is defined: the data's, not a bug.
    if (out.wkb.empty()) throw error(status::input_invalid, "structure " + std::to_string(structures[s].id) + ": PROJ could not take its instance back into the layer's CRS");
    out.bytes_before = geometry_bytes(w->geos, structures[s]);
    out.centroid = native_centroid(w->geos, structures[s]);
    for (const auto& building : structures[r].building_shapes)
      out.building_wkb.push_back(reconstruct::layer_wkb(w->geos, w->frame, reconstruct::place(building, at), structures[s].origin_lonlat));
  }, 16);
  return shapes;
}

instance_rows make_instance_rows(const geom::assembly& built, const geom::geos_context& geos, const dictionary::discovery& d,
                                 std::vector<instance_shapes>& shapes, const progress& progress, double from, double to, std::size_t first) {
  const auto& structures = built.structures;
  const std::size_t count = shapes.size();
  // dx, dy: from the word's centroid to the instance's, in the layer's own coordinates.
  // A word's is made when an instance first needs it (a merge's discovery lists words whose
  // representatives are not among these structures).
  std::vector<std::optional<geom::point>> word_centroids(d.words.size());
  instance_rows out;
  out.instances.reserve(count);
  instance_measures& m = out.measures;
  m.errors.resize(count);
  m.ious.resize(count);
  m.hausdorff.resize(count);
  io::row_builder instance_row("instances"), building_row("instance_buildings");
  for (std::size_t k = 0; k < count; ++k) {
    progress.check();
    const std::size_t s = first + k;
    const auto& inst = d.instances[s];
    const std::size_t r = d.words[inst.word].representative;
    const geom::point centroid = shapes[k].centroid;
    auto& word_centroid = word_centroids[inst.word];
    if (!word_centroid) word_centroid = native_centroid(geos, structures[r]);
    const auto& f = shapes[k].fit;
    if (!f) ++m.failed_fits;
    m.errors[k] = inst.alignment.distance;
    m.ious[k] = f ? f->iou : NAN;
    m.hausdorff[k] = f ? f->hausdorff_m : NAN;
    m.bytes_before += shapes[k].bytes_before;
    const auto& st = structures[s];
    out.instances.push_back(instance_row.set("structure_id", st.id)
                                .set("parcel_fid", st.source_fid)
                                .set("parcel_fids", joined(st.parcel_fids))
                                .set("word_id", static_cast<std::int64_t>(inst.word) + 1)
                                .set("rotation_deg", inst.alignment.rotation_deg)
                                .set("mirrored", static_cast<std::int64_t>(inst.alignment.mirrored ? 1 : 0))
                                .set("dx", centroid.x - word_centroid->x)
                                .set("dy", centroid.y - word_centroid->y)
                                .set("error_m", m.errors[k])
                                .set("parcel_error_m", inst.alignment.parcel_term)
                                .set("building_error_m", inst.alignment.building_term)
                                .set("iou", f ? io::field_value(f->iou) : io::field_value(std::monostate{}))
                                .set("hausdorff_m", f ? io::field_value(f->hausdorff_m) : io::field_value(std::monostate{}))
                                .set("cluster_id", static_cast<std::int64_t>(d.cluster_of[r]))
                                .take(std::move(shapes[k].wkb)));
    for (std::size_t b = 0; b < shapes[k].building_wkb.size(); ++b) {
      auto& bw = shapes[k].building_wkb[b];
      if (bw.empty()) continue;
      out.buildings.push_back(building_row.set("structure_id", st.id)
                                  .set("word_id", static_cast<std::int64_t>(inst.word) + 1)
                                  .set("word_building_fid", structures[r].building_fids[b])
                                  .set("height_m", optional_field(structures[r].height_m))
                                  .take(std::move(bw)));
    }
    std::vector<std::vector<unsigned char>>().swap(shapes[k].building_wkb);
    if (k % 512 == 0) progress.report(from + (to - from) * static_cast<double>(k) / static_cast<double>(count), "instances");
  }
  return out;
}

void instance_measures::append(const instance_measures& block) {
  errors.insert(errors.end(), block.errors.begin(), block.errors.end());
  ious.insert(ious.end(), block.ious.begin(), block.ious.end());
  hausdorff.insert(hausdorff.end(), block.hausdorff.begin(), block.hausdorff.end());
  bytes_before += block.bytes_before;
  failed_fits += block.failed_fits;
}

}  // namespace urbandict::run::detail
