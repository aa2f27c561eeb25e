// The acquisition_sites layer of real builds (Bubeneč; Tenerife with lambda 0.5, whose sites
// hold several words), checked against a ranking recomputed here from the clusters layer: the
// order, every value, the cumulative share reaching 1 (every structure is served by a word,
// and every word stands in a site), and the hull of each site.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "core/progress.hpp"
#include "io/result_source.hpp"
#include "run/run.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

using nlohmann::json;

void expect_ranking_from_clusters(const std::string& path) {
  const io::result_dataset r = io::read_result(path);
  const std::size_t n = r.structures.size();
  ASSERT_FALSE(r.clusters.empty());
  // The ranking, from the clusters layer alone: served per metre of radius, highest first;
  // then more structures served; then the lower cluster id.
  std::vector<io::result_cluster> expected = r.clusters;
  std::sort(expected.begin(), expected.end(), [](const io::result_cluster& a, const io::result_cluster& b) {
    const double wa = static_cast<double>(a.structures_served) / a.radius_m, wb = static_cast<double>(b.structures_served) / b.radius_m;
    if (wa != wb) return wa > wb;
    if (a.structures_served != b.structures_served) return a.structures_served > b.structures_served;
    return a.cluster_id < b.cluster_id;
  });
  ASSERT_EQ(r.acquisition_sites.size(), expected.size()) << path;
  std::int64_t cumulative = 0;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const auto& site = r.acquisition_sites[i];
    const auto& cluster = expected[i];
    cumulative += cluster.structures_served;
    EXPECT_EQ(site.rank, static_cast<std::int64_t>(i) + 1);
    EXPECT_EQ(site.cluster_id, cluster.cluster_id) << "rank " << i + 1;
    EXPECT_EQ(site.word_count, cluster.word_count);
    EXPECT_EQ(site.structures_served, cluster.structures_served);
    EXPECT_EQ(site.radius_m, cluster.radius_m);
    ASSERT_TRUE(site.served_per_m.has_value());
    EXPECT_DOUBLE_EQ(*site.served_per_m, static_cast<double>(cluster.structures_served) / cluster.radius_m);
    EXPECT_EQ(site.cumulative_served, cumulative);
    EXPECT_DOUBLE_EQ(site.cumulative_share, static_cast<double>(cumulative) / static_cast<double>(n));
    EXPECT_EQ(site.geometry, cluster.geometry) << "the site's hull";
    if (i > 0) {
      EXPECT_GE(*r.acquisition_sites[i - 1].served_per_m, *site.served_per_m);
    }
  }
  // Every structure is served by a word, and every word stands in a site: the whole city.
  EXPECT_EQ(r.acquisition_sites.back().cumulative_served, static_cast<std::int64_t>(n));
  EXPECT_EQ(r.acquisition_sites.back().cumulative_share, 1.0);
}

TEST(AcquisitionSites, RankedByStructuresServedPerMetreOfRadius) {
  const std::string dir = test::scratch_dir("acquisition");
  const std::string b = test::sample_data("bubenec.gpkg"), t = test::sample_data("tenerife.gpkg");
  const json builds[] = {
      {{"parcels", b}, {"parcels_layer", "plots"}, {"buildings", b}, {"buildings_layer", "buildings"}, {"eps", 1.0}, {"output", dir + "/b.gpkg"}},
      {{"parcels", t}, {"parcels_layer", "parcels"}, {"buildings", t}, {"buildings_layer", "buildings"}, {"floors_field", "floors"},
       {"eps", 2.0}, {"lambda", 0.5}, {"output", dir + "/t.gpkg"}}};
  for (const auto& p : builds) {
    run::execute(json({{"algorithm", "build"}, {"parameters", p}}).dump(), progress());
    expect_ranking_from_clusters(p["output"]);
  }
  // The cut writes it too, for its own sites.
  run::execute(json({{"algorithm", "cut"}, {"parameters", {{"result", dir + "/b.gpkg"}, {"eps", 0.5}, {"output", dir + "/c.gpkg"}}}}).dump(), progress());
  expect_ranking_from_clusters(dir + "/c.gpkg");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace urbandict
