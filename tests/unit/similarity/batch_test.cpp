// The batched rotation search against the pair-at-a-time compare(), on every pair of the real
// Bubenec plots and Tenerife parcels: its upper bound is never below the exact distance, its
// coarse distance is close to it, and it picks the same rotation step.
#include <gtest/gtest.h>

#include "similarity/batch.hpp"
#include "support/engine_support.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

class BatchOnRealLayers : public ::testing::TestWithParam<bool> {};

TEST_P(BatchOnRealLayers, UpperBoundHoldsAndMatchesCompare) {
  const bool mirror = GetParam();
  for (const auto& [path, layer] : std::vector<std::pair<std::string, std::string>>{
           {test::sample_data("bubenec.gpkg"), "plots"}, {test::sample_data("tenerife.gpkg"), "parcels"}}) {
    test::built_structures b;
    test::build_structures(b, {path, layer}, {});
    std::vector<similarity::signature> sigs;
    for (const auto& s : b.result.structures) sigs.push_back(similarity::boundary_signature(s, 64));
    std::vector<similarity::prepared> all;
    for (const auto& s : sigs) all.push_back(similarity::prepare(s));
    similarity::compare_options options;
    options.mirror = mirror;
    const auto batch = similarity::make_batch(all, options);
    std::vector<similarity::coarse_result> out(all.size());
    std::size_t pairs = 0, same_step = 0, same_side = 0;
    double gap = 0;
    for (std::size_t q = 0; q < all.size(); ++q) {
      similarity::coarse_compare(all[q], batch, 0, all.size(), options, out.data());
      for (std::size_t c = 0; c < all.size(); ++c) {
        const auto exact = similarity::compare(all[q], all[c], options);
        ASSERT_GE(out[c].upper_bound, exact.distance - 1e-6) << q << " " << c;
        ASSERT_GE(out[c].upper_bound, out[c].distance);
        gap += std::abs(out[c].distance - exact.distance) / (1.0 + exact.distance);
        const double step = 360.0 / 64;
        double diff = std::fmod(std::abs(out[c].shift * step - exact.rotation_deg), 360.0);
        diff = std::min(diff, 360.0 - diff);
        // With mirroring, near-symmetric lots have two almost equal alignments: the step is
        // compared where both searches chose the same side.
        if (out[c].mirrored == exact.mirrored) {
          same_side += 1;
          same_step += diff <= step ? 1 : 0;
        }
        if (!mirror) {
          ASSERT_FALSE(out[c].mirrored);
        }
        ++pairs;
      }
    }
    EXPECT_LT(gap / static_cast<double>(pairs), 0.05) << path << ": on average the band-limited search is close to the refined distance";
    EXPECT_GT(static_cast<double>(same_step), 0.97 * static_cast<double>(same_side)) << path;
    EXPECT_GT(static_cast<double>(same_side), (mirror ? 0.75 : 1.0) * static_cast<double>(pairs) - 0.5) << path;
  }
}

INSTANTIATE_TEST_SUITE_P(Mirror, BatchOnRealLayers, ::testing::Values(false, true));

}  // namespace
}  // namespace urbandict
