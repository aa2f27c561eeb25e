// The build's progress plan: each stage's span is its measured share of the time, for the
// city's size; the spans tile [0, 1] in the pipeline's order, and a list of eps shares the
// per-result stages evenly.
#include <gtest/gtest.h>

#include <numeric>

#include "run/build_progress.hpp"

namespace urbandict::run {
namespace {

TEST(BuildProgress, SpansTileTheBarInTheOrderOfTheStages) {
  for (const std::size_t n : {1, 300, 2000, 10000, 1000000}) {
    build_progress_plan plan;
    plan.set_structures(n);
    double at = 0;
    for (std::size_t i = 0; i < build_stage_count; ++i) {
      const auto [from, to] = plan.span(static_cast<build_stage>(i));
      EXPECT_DOUBLE_EQ(from, at) << n << " stage " << i;
      EXPECT_GT(to, from) << n << " stage " << i;
      at = to;
    }
    EXPECT_NEAR(at, 1.0, 1e-12) << n;
    // Three results share the per-result stages, one after the other.
    EXPECT_DOUBLE_EQ(plan.result_span(0, 3).first, plan.span(build_stage::structures).first);
    EXPECT_DOUBLE_EQ(plan.result_span(0, 3).second, plan.result_span(1, 3).first);
    EXPECT_NEAR(plan.result_span(2, 3).second, 1.0, 1e-12);
    EXPECT_LT(plan.structures_end_within_result(), plan.search_end_within_result());
    EXPECT_LT(plan.search_end_within_result(), plan.instances_end_within_result());
    EXPECT_LT(plan.instances_end_within_result(), 1.0);
  }
}

TEST(BuildProgress, TheSearchsShareGrowsWithTheCityAsMeasured) {
  for (const auto& shares : {sample_city_shares, large_city_shares})
    EXPECT_NEAR(std::accumulate(shares.begin(), shares.end(), 0.0), 1.0, 1e-9);
  const auto dictionary = static_cast<std::size_t>(build_stage::dictionary);
  EXPECT_DOUBLE_EQ(shares_for(100)[dictionary], sample_city_shares[dictionary]);   // clamped below
  EXPECT_DOUBLE_EQ(shares_for(500000)[dictionary], large_city_shares[dictionary]);  // and above
  double last = 0;
  for (const std::size_t n : {300, 1000, 3000, 10000}) {
    EXPECT_GE(shares_for(n)[dictionary], last) << n;
    last = shares_for(n)[dictionary];
  }
  // At the large measured size a stage's span is its share of the time after the read.
  build_progress_plan plan;
  plan.set_structures(large_city_structures);
  const auto [from, to] = plan.span(build_stage::dictionary);
  EXPECT_NEAR(to - from, large_city_shares[dictionary], 1e-9);
}

}  // namespace
}  // namespace urbandict::run
