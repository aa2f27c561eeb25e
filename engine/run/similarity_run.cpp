#include "run/similarity_run.hpp"

#include <algorithm>

#include "core/error.hpp"
#include "similarity/neighbours.hpp"
#include "similarity/signature.hpp"

namespace urbandict::run {

using nlohmann::json;

const geom::structure& structure_by_fid(const geom::assembly& built, std::int64_t fid, const std::string& parameter) {
  for (const auto& s : built.structures) {
    const auto& fids = s.source == "parcels" ? s.parcel_fids : s.building_fids;
    if (std::binary_search(fids.begin(), fids.end(), fid)) return s;
  }
  const std::string source = !built.structures.empty() ? built.structures.front().source : "parcels";
  for (const auto& r : built.rejected)
    if (r.source == source && r.fid == fid)
      throw error(status::input_invalid, "parameters." + parameter + ": " + source + " feature " + std::to_string(fid) +
                                             " was rejected (" + r.reason + ": " + r.detail + ")");
  throw error(status::input_invalid, "parameters." + parameter + ": no " + source + " feature has FID " + std::to_string(fid));
}

namespace {

json structure_json(const geom::structure& s, const similarity::signature& sig) {
  return {{"structure_id", s.id}, {"source_fid", s.source_fid}, {"parcel_fids", s.parcel_fids}, {"building_fids", s.building_fids},
          {"area_m2", s.area_m2}, {"mean_radius_m", sig.mean_radius},
          {"height_m", s.height_m ? json(*s.height_m) : json(nullptr)}};
}

}  // namespace

json compare_section(const algorithms::compare_params& p, const geom::assembly& built, const similarity::image_sampler* images) {
  const auto& a = structure_by_fid(built, p.fid_a, "fid_a");
  const auto& b = structure_by_fid(built, p.fid_b, "fid_b");
  const int angles = p.angles, oversample = p.oversample, rings = p.rings;
  const auto sig_a = similarity::boundary_signature(a, angles, oversample);
  const auto sig_b = similarity::boundary_signature(b, angles, oversample);
  auto options = compare_options_from(p);
  auto prepared_a = similarity::prepare(sig_a), prepared_b = similarity::prepare(sig_b);
  std::optional<similarity::image_signature> image_a, image_b;
  if (images != nullptr && options.image_weight > 0) {
    image_a = images->sample(a, sig_a, angles, rings);
    image_b = images->sample(b, sig_b, angles, rings);
    prepared_a.image = &*image_a;
    prepared_b.image = &*image_b;
  }
  const auto c = similarity::compare(prepared_a, prepared_b, options);
  json section = {{"a", structure_json(a, sig_a)}, {"b", structure_json(b, sig_b)},
                  {"distance", c.distance}, {"rotation_deg", c.rotation_deg}, {"mirrored", c.mirrored},
                  {"parcel_term", c.parcel_term}, {"building_term", c.building_term}, {"height_term", c.height_term},
                  {"image_term", c.image_term ? json(*c.image_term) : json(nullptr)},
                  {"lower_bound", similarity::spectral_lower_bound(prepared_a, prepared_b, options)},
                  {"units", options.units == similarity::error_units::relative ? "relative" : "metres"},
                  {"norm", options.norm == similarity::error_norm::max ? "max" : "rms"}};
  if (image_a) {
    section["a"]["image_coverage"] = image_a->coverage;
    section["b"]["image_coverage"] = image_b->coverage;
  }
  return section;
}

json neighbours_section(const algorithms::neighbours_params& p, const geom::assembly& built, const similarity::image_sampler* images, const progress& progress) {
  const auto& query = structure_by_fid(built, p.fid, "fid");
  const int angles = p.angles, oversample = p.oversample, rings = p.rings;
  similarity::knn_options knn;
  knn.compare = compare_options_from(p);
  knn.k = p.k;
  knn.how = p.candidates == algorithms::choice::candidates::size_window ? similarity::knn_options::method::size_window
                                                                         : similarity::knn_options::method::exact;
  knn.window = p.window;
  std::vector<similarity::signature> sigs;
  sigs.reserve(built.structures.size());
  std::size_t query_index = 0;
  for (std::size_t i = 0; i < built.structures.size(); ++i) {
    if (&built.structures[i] == &query) query_index = i;
    sigs.push_back(similarity::boundary_signature(built.structures[i], angles, oversample));
    if (i % 1024 == 0) progress.report(0.5 * static_cast<double>(i) / static_cast<double>(built.structures.size()), "signatures");
  }
  std::vector<similarity::image_signature> patches;
  if (images != nullptr && knn.compare.image_weight > 0) {
    patches.reserve(sigs.size());
    for (std::size_t i = 0; i < sigs.size(); ++i) {
      patches.push_back(images->sample(built.structures[i], sigs[i], angles, rings));
      if (i % 256 == 0) progress.report(0.5 + 0.3 * static_cast<double>(i) / static_cast<double>(sigs.size()), "image signatures");
    }
  }
  std::vector<similarity::prepared> all;
  all.reserve(sigs.size());
  for (std::size_t i = 0; i < sigs.size(); ++i) {
    all.push_back(similarity::prepare(sigs[i]));
    if (!patches.empty()) all.back().image = &patches[i];
  }
  progress.report(0.85, "neighbours");
  similarity::knn_statistics statistics;
  const auto found = similarity::nearest_of(query_index, all, knn, &statistics);
  json list = json::array();
  for (const auto& n : found) {
    const auto& s = built.structures[n.index];
    list.push_back({{"structure_id", s.id}, {"source_fid", s.source_fid}, {"parcel_fids", s.parcel_fids},
                    {"distance", n.distance}, {"rotation_deg", n.rotation_deg}, {"mirrored", n.mirrored}});
  }
  return {{"query", structure_json(query, sigs[query_index])}, {"k", knn.k}, {"candidates", std::string(name(p.candidates))},
          {"compares", statistics.compares}, {"structures", all.size()},
          {"units", knn.compare.units == similarity::error_units::relative ? "relative" : "metres"}, {"neighbours", list}};
}

}  // namespace urbandict::run
