#include "run/dictionary_run.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "core/stage_clock.hpp"
#include "dictionary/acquisition.hpp"
#include "dictionary/discover.hpp"
#include "dictionary/sites.hpp"
#include "geom/thread_context.hpp"
#include "reconstruct/placement.hpp"
#include "run/rows.hpp"
#include "run/similarity_run.hpp"
#include "similarity/signature.hpp"

namespace urbandict::run {
namespace {

using nlohmann::json;

const char* kind_name(dictionary::step_kind k) {
  switch (k) {
    case dictionary::step_kind::merge: return "merge";
    case dictionary::step_kind::join: return "join";
    case dictionary::step_kind::retire: return "retire";
  }
  return "merge";
}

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

std::size_t geometry_bytes(const geom::geos_context& geos, const GEOSGeometry* g) { return g == nullptr ? 0 : geom::to_wkb(geos, g).size(); }

}  // namespace

dictionary_layer::dictionary_layer(const algorithms::build_params& p, const geom::assembly& built, const geom::geos_context& geos, const geom::metric_frame& frame,
                                   const similarity::image_sampler* images, const progress& progress)
    : spectra(built.structures.size(), p.angles * p.oversample) {
  const auto& structures = built.structures;
  const std::size_t n = structures.size();
  const int angles = p.angles, oversample = p.oversample, rings = p.rings;
  stage_clock clock;
  // Signatures and spectra, once per structure. From here on only the spectra are read
  // (compare, the bound and the sampled error) and the largest ray (the sites, the image
  // patches): each structure's rays, 4 KB of it, go as soon as its spectra are made, so they
  // are never all held at once (at 1 000 000 structures, 4 GB), and the thread reuses their
  // memory for the next structure's.
  progress.report(0.0, "signatures");
  sigs.resize(n);
  all.resize(n);
  parallel_for(n, 0, progress, [&](std::size_t i) {
    sigs[i] = similarity::boundary_signature(structures[i], angles, oversample);
    all[i] = similarity::prepare(sigs[i], spectra.slot(i));
    similarity::release_rays(sigs[i]);
  });
  progress.report(0.05, "signatures");
  if (images != nullptr && p.image_weight > 0) {
    patches.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      patches.push_back(images->sample(structures[i], sigs[i], angles, rings));
      if (i % 256 == 0) progress.report(0.05 + 0.1 * static_cast<double>(i) / static_cast<double>(n), "image signatures");
    }
    for (std::size_t i = 0; i < n; ++i) all[i].image = &patches[i];
  }
  timing["signatures_s"] = clock.lap();
  sites = dictionary::layer_sites(frame, structures, sigs);
  adjacency = dictionary::adjacency(geos, structures, p.adjacency_gap_m);
  timing["adjacency_s"] = clock.lap();
  layer_turn = geom::layer_axis_turns(frame, structures, progress);
  timing["layer_turns_s"] = clock.lap();
}

json build_dictionary(const algorithms::build_params& p, const geom::assembly& built, const geom::geos_context& geos, const geom::metric_frame& frame,
                      const dictionary_layer& layer, const tree_cut* cut, io::output_dataset& output, json& layers,
                      const build_progress_plan& plan, const progress& progress) {
  // This result's share of the bar: its structures layer (written before this is called), its
  // search, its instances (the fits, then the rows), then its layers written.
  const double structures_written = plan.structures_end_within_result(), searched = plan.search_end_within_result(),
               instanced = plan.instances_end_within_result();
  const double rows_from = searched + 0.8 * (instanced - searched);
  const auto& structures = built.structures;
  const std::size_t n = structures.size();
  const auto& sigs = layer.sigs;
  const auto& all = layer.all;
  const auto& sites = layer.sites;
  const auto& adjacency = layer.adjacency;
  const auto& layer_turn = layer.layer_turn;
  json timing = layer.timing;
  stage_clock clock;
  auto lap = [&](const char* stage) { timing[stage] = clock.lap(); };
  dictionary::options o;
  o.compare = compare_options_from(p);
  o.eps = cut != nullptr ? cut->eps : p.eps.front();
  o.lambda = p.lambda;
  o.cluster_radius_max_m = p.cluster_radius_max_m;
  o.candidates = p.k;
  o.retire = p.local_search == algorithms::choice::local_search::retire;
  const double min_iou = p.min_iou;
  // A minimum IoU is checked in the queue itself, so the guarantee covers it too. GEOS
  // contexts are not shared between threads: the check runs under one lock.
  std::mutex iou_lock;
  if (min_iou > 0) {
    o.admissible = [&](std::size_t word, std::size_t member, const similarity::comparison& c) {
      const reconstruct::placement at{sigs[word].centroid, sigs[member].centroid, c.rotation_deg, c.mirrored};
      std::lock_guard<std::mutex> lock(iou_lock);
      const auto overlap = reconstruct::iou(geos, structures[member].shape, reconstruct::place(structures[word].shape, at));
      return overlap && *overlap >= min_iou;
    };
  }
  // Every instance is finally measured on the shapes too (the rays of the word as written
  // onto the structure, turned to the layer's axes: layer.layer_turn), so an independent check
  // of the written layers confirms each error.
  // Each thread keeps the rays of the member it measured last: the words' cover measures one
  // member against several words in a row. Keyed by this run too, so no other run's member
  // (which may sit at the same address) is ever taken for it.
  static std::atomic<std::uint64_t> runs{0};
  const std::uint64_t run_id = ++runs;
  o.held_alignment = [&, run_id](std::size_t word, std::size_t member, const similarity::comparison& found, bool turns) {
    struct kept {
      std::uint64_t run = 0;
      std::size_t member = 0;
      std::optional<reconstruct::member_rays> rays;
    };
    thread_local kept last;
    if (!last.rays || last.run != run_id || last.member != member) {
      last.rays.emplace(structures[member], all[member], layer_turn[member]);
      last.run = run_id;
      last.member = member;
    }
    return reconstruct::held_alignment(structures[word], all[word], *last.rays, all[member], found, o.compare, o.eps, turns);
  };
  const dictionary::discovery d = cut != nullptr ? dictionary::cut(all, sites, adjacency, cut->tree, cut->steps, o, progress.sub(structures_written, searched))
                                                 : dictionary::discover(all, sites, adjacency, o, progress.sub(structures_written, searched));

  lap("dictionary_s");
  progress.report(searched, "fitting instances");
  timing["dictionary_neighbours_s"] = d.stats.neighbours_s;
  timing["dictionary_queue_s"] = d.stats.queue_s;
  timing["dictionary_search_s"] = d.stats.search_s;
  timing["dictionary_scan_s"] = d.stats.scan_s;
  timing["dictionary_cover_s"] = d.stats.cover_s;
  timing["dictionary_mend_s"] = d.stats.mend_s;
  // The neighbour search reuses the queries other threads finished, so its comparison count
  // (not its result) depends on their timing: it goes with the timings.
  timing["neighbour_compares"] = d.stats.neighbour_compares;
  // The reconstructed city: each word laid onto each of its structures.
  std::vector<io::output_row> instance_rows, building_rows;
  instance_rows.reserve(n);
  io::row_builder instance_row("instances"), building_row("instance_buildings");
  std::vector<double> errors(n), ious(n), hausdorff(n);
  std::vector<geom::point> centroids(n);
  for (std::size_t i = 0; i < n; ++i) centroids[i] = native_centroid(geos, structures[i].geometry.get());
  std::size_t bytes_before = 0, failed_fits = 0;
  // Per instance, on every core (a GEOS and PROJ context per thread): the fit (GEOS overlays,
  // the costly part), its geometry and its word's buildings taken back into the layer's CRS
  // through PROJ. Then the rows, in order, on this thread.
  struct instance_shapes {
    std::optional<reconstruct::fit> fit;
    std::vector<unsigned char> wkb;
    std::vector<std::vector<unsigned char>> building_wkb;  // empty where PROJ could not take one back
    std::size_t bytes_before = 0;
  };
  std::vector<instance_shapes> shapes(n);
  {
    geom::thread_contexts pool(frame);
    parallel_for_with(n, 0, progress, [&] { return pool.make(); }, [&](geom::thread_context* w, std::size_t s) {
      const auto& inst = d.instances[s];
      const std::size_t r = d.words[inst.word].representative;
      const reconstruct::placement at{sigs[r].centroid, sigs[s].centroid, inst.alignment.rotation_deg, inst.alignment.mirrored};
      const auto placed = reconstruct::place(structures[r].shape, at);
      instance_shapes& out = shapes[s];
      out.fit = reconstruct::measure_fit(w->geos, structures[s].shape, placed);
      out.wkb = reconstruct::layer_wkb(w->geos, w->frame, placed, structures[s].origin_lonlat);
      // An instance placed beyond where the layer's CRS is defined: the data's, not a bug.
      if (out.wkb.empty()) throw error(status::input_invalid, "structure " + std::to_string(structures[s].id) + ": PROJ could not take its instance back into the layer's CRS");
      out.bytes_before = geometry_bytes(w->geos, structures[s].geometry.get());
      for (const auto& building : structures[r].building_shapes)
        out.building_wkb.push_back(reconstruct::layer_wkb(w->geos, w->frame, reconstruct::place(building, at), structures[s].origin_lonlat));
    }, 16);
  }
  lap("instances_s");
  progress.report(rows_from, "instances");
  for (std::size_t s = 0; s < n; ++s) {
    progress.check();
    const auto& inst = d.instances[s];
    const std::size_t r = d.words[inst.word].representative;
    const auto& f = shapes[s].fit;
    if (!f) ++failed_fits;
    errors[s] = inst.alignment.distance;
    ious[s] = f ? f->iou : NAN;
    hausdorff[s] = f ? f->hausdorff_m : NAN;
    bytes_before += shapes[s].bytes_before;
    const auto& st = structures[s];
    instance_rows.push_back(instance_row.set("structure_id", st.id)
                                .set("parcel_fid", st.source_fid)
                                .set("parcel_fids", joined(st.parcel_fids))
                                .set("word_id", static_cast<std::int64_t>(inst.word) + 1)
                                .set("rotation_deg", inst.alignment.rotation_deg)
                                .set("mirrored", static_cast<std::int64_t>(inst.alignment.mirrored ? 1 : 0))
                                .set("dx", centroids[s].x - centroids[r].x)
                                .set("dy", centroids[s].y - centroids[r].y)
                                .set("error_m", errors[s])
                                .set("parcel_error_m", inst.alignment.parcel_term)
                                .set("building_error_m", inst.alignment.building_term)
                                .set("iou", f ? io::field_value(f->iou) : io::field_value(std::monostate{}))
                                .set("hausdorff_m", f ? io::field_value(f->hausdorff_m) : io::field_value(std::monostate{}))
                                .set("cluster_id", static_cast<std::int64_t>(d.cluster_of[r]))
                                .take(std::move(shapes[s].wkb)));
    for (std::size_t b = 0; b < shapes[s].building_wkb.size(); ++b) {
      auto& bw = shapes[s].building_wkb[b];
      if (bw.empty()) continue;
      building_rows.push_back(building_row.set("structure_id", st.id)
                                  .set("word_id", static_cast<std::int64_t>(inst.word) + 1)
                                  .set("word_building_fid", structures[r].building_fids[b])
                                  .set("height_m", optional_field(structures[r].height_m))
                                  .take(std::move(bw)));
    }
    std::vector<std::vector<unsigned char>>().swap(shapes[s].building_wkb);
    if (s % 512 == 0) progress.report(rows_from + (instanced - rows_from) * static_cast<double>(s) / static_cast<double>(n), "instances");
  }

  lap("instance_rows_s");
  // Words at their real places.
  std::vector<io::output_row> word_rows;
  io::row_builder word_row("dictionary");
  std::size_t bytes_after = 0;
  for (std::size_t w = 0; w < d.words.size(); ++w) {
    const auto& word = d.words[w];
    const auto& st = structures[word.representative];
    word_rows.push_back(word_row.set("word_id", static_cast<std::int64_t>(w) + 1)
                            .set("structure_id", st.id)
                            .set("source_fid", st.source_fid)
                            .set("parcel_fids", joined(st.parcel_fids))
                            .set("member_count", static_cast<std::int64_t>(word.members.size()))
                            .set("max_error_m", word.max_error)
                            .set("mean_error_m", word.mean_error)
                            .set("area_m2", st.area_m2)
                            .set("building_count", static_cast<std::int64_t>(st.building_fids.size()))
                            .set("height_m", optional_field(st.height_m))
                            .set("cluster_id", word.cluster)
                            .take(geom::to_wkb(geos, st.geometry.get())));
    bytes_after += word_rows.back().wkb.size();
  }
  // Each instance is stored as its word and transform: word id, rotation, mirror, dx, dy.
  constexpr std::size_t transform_bytes = 8 + 8 + 1 + 8 + 8;
  bytes_after += n * transform_bytes;

  // Word sites: the clusters that hold words, as the convex hull of their structures.
  std::vector<io::output_row> cluster_rows;
  io::row_builder cluster_row("clusters");
  double site_radius_sum = 0;
  for (const auto& site : d.sites) {
    std::vector<GEOSGeometry*> parts;
    for (const std::size_t s : site.structures) parts.push_back(GEOSGeom_clone_r(geos.handle(), structures[s].geometry.get()));
    const auto collection = geom::own(geos, GEOSGeom_createCollection_r(geos.handle(), GEOS_GEOMETRYCOLLECTION, parts.data(), static_cast<unsigned>(parts.size())));
    const auto hull = collection ? geom::own(geos, GEOSConvexHull_r(geos.handle(), collection.get())) : geom::geometry_ptr(nullptr, {geos.handle()});
    std::string ids;
    for (const std::size_t w : site.words) ids += (ids.empty() ? "" : ",") + std::to_string(w + 1);
    cluster_rows.push_back(cluster_row.set("cluster_id", site.id)
                               .set("word_count", static_cast<std::int64_t>(site.words.size()))
                               .set("structure_count", static_cast<std::int64_t>(site.structures.size()))
                               .set("structures_served", static_cast<std::int64_t>(site.served))
                               .set("radius_m", site.radius_m)
                               .set("word_ids", ids)
                               .take(hull ? geom::to_wkb(geos, hull.get()) : std::vector<unsigned char>{}));
    site_radius_sum += site.radius_m;
  }

  // The word sites again, in the order to survey them; each with its site's hull.
  std::vector<io::output_row> acquisition_rows;
  io::row_builder acquisition_row("acquisition_sites");
  for (const auto& a : dictionary::rank_acquisition_sites(d.sites, n)) {
    const auto& site = d.sites[a.site];
    acquisition_rows.push_back(acquisition_row.set("rank", a.rank)
                                   .set("cluster_id", site.id)
                                   .set("word_count", static_cast<std::int64_t>(site.words.size()))
                                   .set("structures_served", static_cast<std::int64_t>(site.served))
                                   .set("radius_m", site.radius_m)
                                   .set("served_per_m", std::isnan(a.served_per_m) ? io::field_value(std::monostate{}) : io::field_value(a.served_per_m))
                                   .set("cumulative_served", static_cast<std::int64_t>(a.cumulative_served))
                                   .set("cumulative_share", a.cumulative_share)
                                   .take(cluster_rows[a.site].wkb));
  }

  std::vector<io::output_row> tree_rows;
  tree_rows.reserve(d.tree.size());
  io::row_builder tree_row("class_tree");
  for (const auto& t : d.tree)
    tree_rows.push_back(tree_row.set("node", t.node)
                            .set("parent", t.parent == 0 ? io::field_value(std::monostate{}) : io::field_value(t.parent))
                            .set("representative", structures[t.representative].id)
                            .set("representative_fid", structures[t.representative].source_fid)
                            .set("members", static_cast<std::int64_t>(t.members))
                            .set("formed_at_error_m", t.formed_at_error)
                            .set("step", t.step)
                            .take());
  std::vector<io::output_row> step_rows;
  step_rows.reserve(d.steps.size());
  io::row_builder step_row("steps");
  for (const auto& s : d.steps)
    step_rows.push_back(step_row.set("step", s.step)
                            .set("kind", std::string(kind_name(s.kind)))
                            .set("cost", s.cost)
                            .set("queue_key", s.key)
                            .set("words", s.words)
                            .set("clusters", s.clusters)
                            .set("word_sites", s.word_sites)
                            .set("mean_site_radius_m", s.mean_site_radius_m)
                            .set("instancing_benefit", s.words > 0 ? static_cast<double>(n) / static_cast<double>(s.words) : 0.0)
                            .set("clustering_benefit", s.word_sites > 0 ? static_cast<double>(n) / static_cast<double>(s.word_sites) : 0.0)
                            .take());

  progress.report(instanced, "writing");
  layers.push_back({{"name", "dictionary"}, {"features", output.write_layer("dictionary", word_rows)}});
  layers.push_back({{"name", "instances"}, {"features", output.write_layer("instances", instance_rows)}});
  layers.push_back({{"name", "instance_buildings"}, {"features", output.write_layer("instance_buildings", building_rows)}});
  layers.push_back({{"name", "clusters"}, {"features", output.write_layer("clusters", cluster_rows)}});
  layers.push_back({{"name", "acquisition_sites"}, {"features", output.write_layer("acquisition_sites", acquisition_rows)}});
  layers.push_back({{"name", "class_tree"}, {"features", output.write_layer("class_tree", tree_rows)}});
  layers.push_back({{"name", "steps"}, {"features", output.write_layer("steps", step_rows)}});
  // Hosts follow these (GeoPackage related tables): an instance to its word, a word to its site.
  {
    std::vector<std::pair<std::int64_t, std::int64_t>> instance_word, word_site;
    for (std::size_t s = 0; s < n; ++s) instance_word.emplace_back(static_cast<std::int64_t>(s) + 1, static_cast<std::int64_t>(d.instances[s].word) + 1);
    std::vector<std::int64_t> site_fid(d.sites.empty() ? 1 : static_cast<std::size_t>(d.sites.back().id) + 1, 0);
    for (std::size_t i = 0; i < d.sites.size(); ++i) site_fid[static_cast<std::size_t>(d.sites[i].id)] = static_cast<std::int64_t>(i) + 1;
    for (std::size_t w = 0; w < d.words.size(); ++w)
      word_site.emplace_back(static_cast<std::int64_t>(w) + 1, site_fid[static_cast<std::size_t>(d.words[w].cluster)]);
    output.add_relation({"instances", "dictionary", "instance_word", std::move(instance_word)});
    output.add_relation({"dictionary", "clusters", "word_site", std::move(word_site)});
  }

  lap("write_s");
  // The metrics.
  double area_sum = 0, iou_area_sum = 0, error_sum = 0, error_max = 0, iou_min = 1, hausdorff_sum = 0, hausdorff_max = 0;
  std::size_t fitted = 0, hausdorff_measured = 0;
  for (std::size_t s = 0; s < n; ++s) {
    error_sum += errors[s];
    error_max = std::max(error_max, errors[s]);
    if (!std::isfinite(ious[s])) continue;
    ++fitted;
    area_sum += structures[s].area_m2;
    iou_area_sum += ious[s] * structures[s].area_m2;
    iou_min = std::min(iou_min, ious[s]);
    // A distance GEOS could not give (NaN) is left out, not averaged into a NaN (a null in JSON).
    if (!std::isfinite(hausdorff[s])) continue;
    ++hausdorff_measured;
    hausdorff_sum += hausdorff[s];
    hausdorff_max = std::max(hausdorff_max, hausdorff[s]);
  }
  const auto words = static_cast<double>(d.words.size());
  return {{"structures", n},
          {"words", d.words.size()},
          {"words_per_structure", n > 0 ? words / static_cast<double>(n) : 0.0},
          {"eps", o.eps},
          {"units", o.compare.units == similarity::error_units::relative ? "relative" : "metres"},
          {"norm", o.compare.norm == similarity::error_norm::max ? "max" : "rms"},
          {"lambda", o.lambda},
          {"error", {{"mean", n > 0 ? error_sum / static_cast<double>(n) : 0.0}, {"max", error_max}}},
          {"iou", {{"area_weighted_mean", area_sum > 0 ? iou_area_sum / area_sum : 0.0}, {"min", fitted > 0 ? iou_min : 0.0},
                   {"measured", fitted}, {"not_measured", failed_fits}}},
          {"hausdorff_m", {{"mean", hausdorff_measured > 0 ? hausdorff_sum / static_cast<double>(hausdorff_measured) : 0.0}, {"max", hausdorff_max}}},
          {"geometry_bytes", {{"before", bytes_before}, {"after", bytes_after},
                              {"ratio", bytes_before > 0 ? static_cast<double>(bytes_after) / static_cast<double>(bytes_before) : 0.0}}},
          {"word_sites", {{"count", d.sites.size()}, {"mean_radius_m", d.sites.empty() ? 0.0 : site_radius_sum / static_cast<double>(d.sites.size())},
                          {"clusters", d.cluster_of.empty() ? 0 : *std::max_element(d.cluster_of.begin(), d.cluster_of.end())}}},
          {"queue", {{"candidate_pairs", d.stats.candidate_pairs},
                     {"compares", d.stats.compares}, {"merges", d.stats.merges}, {"joins", d.stats.joins},
                     {"words_after_queue", d.stats.words_after_queue}, {"retired", d.stats.retired},
                     {"shape_moved", d.stats.shape_moved}, {"shape_words", d.stats.shape_words}, {"shape_mended", d.stats.shape_mended}, {"adjacency_edges", adjacency.size()}}},
          {"timing", timing}};
}

}  // namespace urbandict::run
