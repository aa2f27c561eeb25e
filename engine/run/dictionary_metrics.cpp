// The report's "dictionary" section of a result: sizes, errors, fits, geometry bytes, word
// sites and the queue's counts.
#include <algorithm>
#include <cmath>

#include "run/detail/dictionary_stages.hpp"

namespace urbandict::run::detail {

nlohmann::json dictionary_metrics(const geom::assembly& built, const dictionary_layer& layer, const dictionary::options& o,
                                  const dictionary::discovery& d, const instance_measures& m, std::size_t bytes_after, nlohmann::json timing) {
  const auto& structures = built.structures;
  metric_sums sums;
  for (std::size_t s = 0; s < structures.size(); ++s) sums.add(structures[s], m.errors[s], m.ious[s], m.hausdorff[s]);
  sums.failed_fits = m.failed_fits;
  sums.bytes_before = m.bytes_before;
  double site_radius_sum = 0;
  for (const auto& site : d.sites) site_radius_sum += site.radius_m;
  nlohmann::json out = sums.section(o, d.words.size(), bytes_after);
  out.update(nlohmann::json{
          {"word_sites", {{"count", d.sites.size()}, {"mean_radius_m", d.sites.empty() ? 0.0 : site_radius_sum / static_cast<double>(d.sites.size())},
                          {"clusters", d.cluster_of.empty() ? 0 : *std::max_element(d.cluster_of.begin(), d.cluster_of.end())}}},
          {"queue", {{"candidate_pairs", d.stats.candidate_pairs},
                     {"compares", d.stats.compares}, {"merges", d.stats.merges}, {"joins", d.stats.joins},
                     {"words_after_queue", d.stats.words_after_queue}, {"retired", d.stats.retired},
                     {"shape_moved", d.stats.shape_moved}, {"shape_words", d.stats.shape_words}, {"shape_mended", d.stats.shape_mended},
                     {"adjacency_edges", layer.adjacency.size()}}},
          {"timing", timing}});
  return out;
}

void metric_sums::add(const geom::structure& s, double error, double iou, double hausdorff) {
  ++structures;
  error_sum += error;
  error_max = std::max(error_max, error);
  if (!std::isfinite(iou)) return;
  ++fitted;
  area_sum += s.area_m2;
  iou_area_sum += iou * s.area_m2;
  iou_min = std::min(iou_min, iou);
  if (!std::isfinite(hausdorff)) return;
  ++hausdorff_measured;
  hausdorff_sum += hausdorff;
  hausdorff_max = std::max(hausdorff_max, hausdorff);
}

nlohmann::json metric_sums::section(const dictionary::options& o, std::size_t words, std::size_t bytes_after) const {
  const std::size_t n = structures;
  return {{"structures", n},
          {"words", words},
          {"words_per_structure", n > 0 ? static_cast<double>(words) / static_cast<double>(n) : 0.0},
          {"eps", o.eps},
          {"units", o.compare.units == similarity::error_units::relative ? "relative" : "metres"},
          {"norm", o.compare.norm == similarity::error_norm::max ? "max" : "rms"},
          {"lambda", o.lambda},
          {"error", {{"mean", n > 0 ? error_sum / static_cast<double>(n) : 0.0}, {"max", error_max}}},
          {"iou", {{"area_weighted_mean", area_sum > 0 ? iou_area_sum / area_sum : 0.0}, {"min", fitted > 0 ? iou_min : 0.0},
                   {"measured", fitted}, {"not_measured", failed_fits}}},
          {"hausdorff_m", {{"mean", hausdorff_measured > 0 ? hausdorff_sum / static_cast<double>(hausdorff_measured) : 0.0}, {"max", hausdorff_max}}},
          {"geometry_bytes", {{"before", bytes_before}, {"after", bytes_after},
                              {"ratio", bytes_before > 0 ? static_cast<double>(bytes_after) / static_cast<double>(bytes_before) : 0.0}}}};
}

}  // namespace urbandict::run::detail
