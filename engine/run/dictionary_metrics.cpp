// The report's "dictionary" section of a result: sizes, errors, fits, geometry bytes, word
// sites and the queue's counts.
#include <algorithm>
#include <cmath>

#include "run/detail/dictionary_stages.hpp"

namespace urbandict::run::detail {

nlohmann::json dictionary_metrics(const geom::assembly& built, const dictionary_layer& layer, const dictionary::options& o,
                                  const dictionary::discovery& d, const instance_measures& m, std::size_t bytes_after, nlohmann::json timing) {
  const auto& structures = built.structures;
  const std::size_t n = structures.size();
  const auto& errors = m.errors;
  const auto& ious = m.ious;
  const auto& hausdorff = m.hausdorff;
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
  double site_radius_sum = 0;
  for (const auto& site : d.sites) site_radius_sum += site.radius_m;
  const std::size_t bytes_before = m.bytes_before;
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
                   {"measured", fitted}, {"not_measured", m.failed_fits}}},
          {"hausdorff_m", {{"mean", hausdorff_measured > 0 ? hausdorff_sum / static_cast<double>(hausdorff_measured) : 0.0}, {"max", hausdorff_max}}},
          {"geometry_bytes", {{"before", bytes_before}, {"after", bytes_after},
                              {"ratio", bytes_before > 0 ? static_cast<double>(bytes_after) / static_cast<double>(bytes_before) : 0.0}}},
          {"word_sites", {{"count", d.sites.size()}, {"mean_radius_m", d.sites.empty() ? 0.0 : site_radius_sum / static_cast<double>(d.sites.size())},
                          {"clusters", d.cluster_of.empty() ? 0 : *std::max_element(d.cluster_of.begin(), d.cluster_of.end())}}},
          {"queue", {{"candidate_pairs", d.stats.candidate_pairs},
                     {"compares", d.stats.compares}, {"merges", d.stats.merges}, {"joins", d.stats.joins},
                     {"words_after_queue", d.stats.words_after_queue}, {"retired", d.stats.retired},
                     {"shape_moved", d.stats.shape_moved}, {"shape_words", d.stats.shape_words}, {"shape_mended", d.stats.shape_mended},
                     {"adjacency_edges", layer.adjacency.size()}}},
          {"timing", timing}};
}

}  // namespace urbandict::run::detail
