// Every geometry problem of tests/data/bad/geometry_problems.gpkg (made from real plots) is
// either repaired and kept or rejected with its reason; nothing disappears.
#include <gtest/gtest.h>

#include <map>

#include <ogrsf_frmts.h>

#include "support/engine_support.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

// FID -> the `case` field of the file.
std::map<std::int64_t, std::string> cases_of(const std::string& path) {
  std::map<std::int64_t, std::string> cases;
  GDALDataset* ds = GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY);
  for (auto& f : *ds->GetLayerByName("plots")) cases[f->GetFID()] = f->GetFieldAsString("case");
  GDALClose(ds);
  return cases;
}

TEST(Repair, EachProblemIsRepairedOrRejectedWithItsReason) {
  const std::string path = test::test_data("bad/geometry_problems.gpkg");
  const auto cases = cases_of(path);
  test::built_structures b;
  test::build_structures(b, {path, "plots"}, {});
  std::map<std::string, std::string> reason_of_case;
  for (const auto& r : b.result.rejected) reason_of_case[cases.at(r.fid)] = r.reason;
  std::map<std::string, int> kept;
  for (const auto& s : b.result.structures) ++kept[cases.at(s.source_fid)];

  EXPECT_EQ(reason_of_case["null"], "null_geometry");
  EXPECT_EQ(reason_of_case["empty"], "empty_geometry");
  EXPECT_EQ(reason_of_case["nan"], "non_finite_coordinate");
  EXPECT_TRUE(reason_of_case["zero_area"] == "zero_area" || reason_of_case["zero_area"] == "below_min_area") << reason_of_case["zero_area"];
  EXPECT_EQ(reason_of_case["sliver"], "below_min_area");
  // Self-intersections and misplaced holes are made valid by GEOS and kept.
  EXPECT_EQ(kept["bowtie"], 1);
  EXPECT_EQ(kept["duplicate_vertex_spike"], 1);
  EXPECT_EQ(kept["hole_outside_shell"], 1);
  EXPECT_EQ(kept["ok"], 12);
  EXPECT_GE(b.result.parcels_repaired, 3);
  // Nothing lost: every feature is a structure or a rejection.
  EXPECT_EQ(b.result.structures.size() + b.result.rejected.size(), cases.size());
  for (const auto& s : b.result.structures) EXPECT_EQ(GEOSisValid_r(b.geos.handle(), s.geometry.get()), 1);
}

TEST(Repair, MixedTypesKeepPolygonsAndRejectTheRest) {
  test::built_structures b;
  test::build_structures(b, {test::test_data("bad/mixed_types.gpkg"), "mixed"}, {});
  EXPECT_EQ(b.result.structures.size(), 5u);
  ASSERT_EQ(b.result.rejected.size(), 3u);
  for (const auto& r : b.result.rejected) {
    EXPECT_EQ(r.reason, "not_polygonal");
    EXPECT_TRUE(r.detail.find("Point") != std::string::npos || r.detail.find("LineString") != std::string::npos) << r.detail;
  }
}

TEST(Repair, CurvedAndThreeDimensionalPlotsAreLinearisedAndFlattened) {
  for (const char* layer : {"plots_z", "plots_curved"}) {
    test::built_structures b;
    test::build_structures(b, {test::test_data("bad/plots_3d_curved.gpkg"), layer}, {});
    EXPECT_TRUE(b.parcels->curved_or_3d_flattened) << layer;
    EXPECT_TRUE(b.result.rejected.empty()) << layer;
    EXPECT_FALSE(b.result.structures.empty()) << layer;
  }
}

}  // namespace
}  // namespace urbandict
