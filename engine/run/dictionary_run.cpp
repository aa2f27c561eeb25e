#include "run/dictionary_run.hpp"

// build_dictionary as its stages (run/detail/dictionary_stages.hpp) in order, and the layer
// every eps of a build shares.
#include <utility>

#include "core/parallel.hpp"
#include "core/stage_clock.hpp"
#include "dictionary/discover.hpp"
#include "dictionary/sites.hpp"
#include "run/detail/dictionary_stages.hpp"
#include "similarity/signature.hpp"

namespace urbandict::run {
namespace {

using nlohmann::json;

// The structures whose instances are made and written at once.
constexpr std::size_t instance_block = 65536;

// The discovery's own timings, with the timings.
void record_discovery_timing(const dictionary::statistics& stats, json& timing) {
  timing["dictionary_neighbours_s"] = stats.neighbours_s;
  timing["dictionary_queue_s"] = stats.queue_s;
  timing["dictionary_search_s"] = stats.search_s;
  timing["dictionary_scan_s"] = stats.scan_s;
  timing["dictionary_cover_s"] = stats.cover_s;
  timing["dictionary_mend_s"] = stats.mend_s;
  // The neighbour search reuses the queries other threads finished, so its comparison count
  // (not its result) depends on their timing: it goes with the timings.
  timing["neighbour_compares"] = stats.neighbour_compares;
}

}  // namespace

dictionary_layer::dictionary_layer(const algorithms::build_params& p, const geom::assembly& built, const geom::geos_context& geos, const geom::metric_frame& frame,
                                   const similarity::image_sampler* images, const progress& progress, layer_scope within)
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
  if (!within.placement_only) {
    sites = dictionary::layer_sites(frame, structures, sigs, within.sites_centre);
    adjacency = dictionary::adjacency(geos, structures, p.adjacency_gap_m);
  }
  timing["adjacency_s"] = clock.lap();
  layer_turn = geom::layer_axis_turns(frame, structures, progress);
  timing["layer_turns_s"] = clock.lap();
}

dictionary_layer::dictionary_layer(const dictionary_layer& first, const dictionary_layer& second) : spectra(0, 0) {
  sigs.reserve(first.sigs.size() + second.sigs.size());
  sigs.insert(sigs.end(), first.sigs.begin(), first.sigs.end());
  sigs.insert(sigs.end(), second.sigs.begin(), second.sigs.end());
  all.resize(sigs.size());
  std::size_t i = 0;
  for (const dictionary_layer* part : {&first, &second})
    for (const similarity::prepared& from : part->all) {
      similarity::prepared& to = all[i];
      to.sig = &sigs[i++];
      to.image = from.image;
      to.parcel_spectrum = from.parcel_spectrum;
      to.building_spectrum = from.building_spectrum;
      to.parcel_energy = from.parcel_energy;
      to.building_energy = from.building_energy;
    }
  layer_turn.reserve(sigs.size());
  layer_turn.insert(layer_turn.end(), first.layer_turn.begin(), first.layer_turn.end());
  layer_turn.insert(layer_turn.end(), second.layer_turn.begin(), second.layer_turn.end());
}

json build_dictionary(const algorithms::build_params& p, const geom::assembly& built, const geom::geos_context& geos, const geom::metric_frame& frame,
                      const dictionary_layer& layer, const tree_cut* cut, io::output_dataset& output, json& layers,
                      const build_progress_plan& plan, const progress& progress) {
  // This result's share of the bar: its structures layer (written before this is called), its
  // search, its instances (the fits, then the rows), then its layers written.
  const double structures_written = plan.structures_end_within_result(), searched = plan.search_end_within_result(),
               instanced = plan.instances_end_within_result();
  const std::size_t n = built.structures.size();
  json timing = layer.timing;
  stage_clock clock;
  auto lap = [&](const char* stage) { timing[stage] = clock.lap(); };
  dictionary::options o = detail::dictionary_options(p, cut);
  detail::shape_checks checks(built, geos, layer, o.threads);
  checks.attach(o, p.min_iou);
  const dictionary::discovery d = cut != nullptr ? dictionary::cut(layer.all, layer.sites, layer.adjacency, cut->tree, cut->steps, o, progress.sub(structures_written, searched))
                                                 : dictionary::discover(layer.all, layer.sites, layer.adjacency, o, progress.sub(structures_written, searched));
  lap("dictionary_s");
  record_discovery_timing(d.stats, timing);
  auto write = [&](const char* name, const std::vector<io::output_row>& rows) { layers.push_back({{"name", name}, {"features", output.write_layer(name, rows)}}); };
  const std::vector<io::output_row> word_rows = detail::word_rows(built, geos, d);
  std::size_t bytes_after = 0;
  for (const auto& row : word_rows) bytes_after += row.wkb.size();
  // Each instance is stored as its word and transform: word id, rotation, mirror, dx, dy.
  constexpr std::size_t transform_bytes = 8 + 8 + 1 + 8 + 8;
  bytes_after += n * transform_bytes;
  write("dictionary", word_rows);
  // The instances a block at a time, each block's rows written as soon as they are made: a
  // city's instance geometries are never all held. instances_s times the fits, instance_rows_s
  // the rows and their writing.
  detail::instance_measures measures;
  std::int64_t instance_count = 0, building_count = 0;
  double instances_s = 0, rows_s = 0;
  auto at = [&](std::size_t s) { return searched + (instanced - searched) * static_cast<double>(s) / static_cast<double>(std::max<std::size_t>(1, n)); };
  for (std::size_t first = 0, last = 0;; first = last) {  // once at least: an empty layer is written too
    last = std::min(n, first + instance_block);
    const double rows_at = at(first) + 0.8 * (at(last) - at(first));
    progress.report(at(first), "fitting instances");
    std::vector<detail::instance_shapes> shapes = detail::reconstruct_instances(built, frame, layer, d, progress.sub(at(first), rows_at), first, last);
    instances_s += clock.lap();
    detail::instance_rows rows = detail::make_instance_rows(built, geos, d, shapes, progress, rows_at, at(last), first);
    shapes = {};
    instance_count += output.append_layer("instances", rows.instances);
    building_count += output.append_layer("instance_buildings", rows.buildings);
    measures.append(rows.measures);
    rows_s += clock.lap();
    if (last >= n) break;
  }
  timing["instances_s"] = instances_s;
  timing["instance_rows_s"] = rows_s;
  layers.push_back({{"name", "instances"}, {"features", instance_count}});
  layers.push_back({{"name", "instance_buildings"}, {"features", building_count}});
  const std::vector<io::output_row> cluster_rows = detail::cluster_rows(built, geos, d);
  const std::vector<io::output_row> acquisition_rows = detail::acquisition_rows(d, n, cluster_rows);
  progress.report(instanced, "writing");
  write("clusters", cluster_rows);
  write("acquisition_sites", acquisition_rows);
  layers.push_back({{"name", "class_tree"}, {"features", detail::write_class_tree(built, d, output)}});
  layers.push_back({{"name", "steps"}, {"features", detail::write_steps(d, n, output)}});
  // Hosts follow these (GeoPackage related tables): an instance to its word, a word to its site.
  detail::add_relations(d, output);
  lap("write_s");
  return detail::dictionary_metrics(built, layer, o, d, measures, bytes_after, std::move(timing));
}

}  // namespace urbandict::run
