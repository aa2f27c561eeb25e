// Structures from real parcels and buildings: each building on the parcel holding most of it,
// parcels joined by buildings that span them, heights from a field or floors, building-only
// structures, and buildings on no parcel reported.
#include <gtest/gtest.h>

#include <set>

#include "support/engine_support.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

using test::sample_data;

TEST(Structures, BubenecBuildingsSitOnTheirParcels) {
  test::built_structures b;
  test::build_structures(b, {sample_data("bubenec.gpkg"), "plots"}, {sample_data("bubenec.gpkg"), "buildings"});
  std::size_t buildings = 0;
  std::set<std::int64_t> seen;
  for (const auto& s : b.result.structures) {
    buildings += s.building_fids.size();
    EXPECT_EQ(s.building_fids.size(), s.building_shapes.size());
    for (auto fid : s.building_fids) EXPECT_TRUE(seen.insert(fid).second) << "building " << fid << " assigned twice";
    EXPECT_LE(s.building_area_m2, s.area_m2 * 1.05) << s.source_fid;
  }
  EXPECT_EQ(buildings, 144u);
  EXPECT_EQ(b.result.buildings_on_no_parcel, 0);
  // Ids are 1..N in the order of the lowest source FID.
  for (std::size_t i = 0; i < b.result.structures.size(); ++i) {
    EXPECT_EQ(b.result.structures[i].id, static_cast<std::int64_t>(i) + 1);
    if (i > 0) {
      EXPECT_LT(b.result.structures[i - 1].source_fid, b.result.structures[i].source_fid);
    }
  }
}

TEST(Structures, BuildingsSpanningParcelsJoinThem) {
  // Tenerife's dissolved buildings often cover several cadastral parcels.
  geom::assembly_options strict, loose;
  strict.building_share_min = 1.0;  // only the home parcel: nothing joins
  loose.building_share_min = 0.05;
  test::built_structures a, b;
  test::build_structures(a, {sample_data("tenerife.gpkg"), "parcels"}, {sample_data("tenerife.gpkg"), "buildings", "floors"}, strict);
  test::build_structures(b, {sample_data("tenerife.gpkg"), "parcels"}, {sample_data("tenerife.gpkg"), "buildings", "floors"}, loose);
  std::size_t joined = 0;
  for (const auto& s : b.result.structures) {
    if (s.parcel_fids.size() < 2) continue;
    ++joined;
    EXPECT_TRUE(std::is_sorted(s.parcel_fids.begin(), s.parcel_fids.end()));
    EXPECT_EQ(s.source_fid, s.parcel_fids.front());
    EXPECT_FALSE(s.building_fids.empty());
  }
  for (const auto& s : a.result.structures) EXPECT_EQ(s.parcel_fids.size(), 1u);
  EXPECT_GT(joined, 0u);
  std::size_t parcels_in_b = 0;
  for (const auto& s : b.result.structures) parcels_in_b += s.parcel_fids.size();
  EXPECT_EQ(parcels_in_b, a.result.structures.size());  // joining loses no parcel
}

TEST(Structures, FloorsTimesStoreyHeight) {
  geom::assembly_options options;
  options.height_per_unit = 3.0;
  test::built_structures b;
  test::build_structures(b, {}, {sample_data("tenerife.gpkg"), "buildings", "floors"}, options);
  ASSERT_EQ(b.result.structures.size(), 112u);
  EXPECT_EQ(b.result.heights_missing, 1);  // the one building with no floor count
  std::size_t with_height = 0;
  for (const auto& s : b.result.structures) {
    if (!s.height_m) continue;
    ++with_height;
    EXPECT_NEAR(std::fmod(*s.max_height_m, 3.0), 0.0, 1e-9);
  }
  EXPECT_EQ(with_height, 111u);
}

TEST(Structures, HeightFieldInMetres) {
  test::built_structures b;
  test::build_structures(b, {}, {sample_data("alexandria.gpkg"), "buildings", "HEIGHT"});
  ASSERT_EQ(b.result.structures.size(), 84u);
  for (const auto& s : b.result.structures) {
    ASSERT_TRUE(s.height_m);
    EXPECT_GE(*s.height_m, 3.8);
    EXPECT_LE(*s.height_m, 17.6);
    EXPECT_EQ(s.source, "buildings");
    EXPECT_EQ(s.building_fids, std::vector<std::int64_t>{s.source_fid});
  }
}

TEST(Structures, BuildingsOnNoParcelAreReported) {
  test::built_structures b;
  test::build_structures(b, {sample_data("bubenec.gpkg"), "plots"}, {test::test_data("bad/buildings_outside.gpkg"), "buildings"});
  EXPECT_EQ(b.result.buildings_on_no_parcel, 3);
  std::size_t reported = 0;
  for (const auto& r : b.result.rejected)
    if (r.reason == "building_on_no_parcel") {
      ++reported;
      EXPECT_FALSE(r.wkb.empty());
    }
  EXPECT_EQ(reported, 3u);
}

}  // namespace
}  // namespace urbandict
