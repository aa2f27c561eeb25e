// The fit of a word laid onto a structure: the Hausdorff distance of the boundaries equals
// GEOS's densified discrete Hausdorff distance on real parcels, words far off and near.
#include <gtest/gtest.h>

#include <cmath>

#include "reconstruct/placement.hpp"
#include "support/engine_support.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

using test::sample_data;

double geos_hausdorff(const geom::geos_context& geos, const geom::local_shape& a, const geom::local_shape& b) {
  const auto ga = reconstruct::local_geometry(geos, a), gb = reconstruct::local_geometry(geos, b);
  const auto ba = geom::own(geos, GEOSBoundary_r(geos.handle(), ga.get()));
  const auto bb = geom::own(geos, GEOSBoundary_r(geos.handle(), gb.get()));
  double d = NAN;
  EXPECT_EQ(GEOSHausdorffDistanceDensify_r(geos.handle(), ba.get(), bb.get(), 0.25, &d), 1);
  return d;
}

// Every structure of a real layer against two words: the next structure (a different shape,
// metres away) and itself turned and mirrored about its centroid (centimetres to metres away).
void expect_same_as_geos(const test::layer_ref& parcels) {
  test::built_structures b;
  test::build_structures(b, parcels, {});
  const auto& s = b.result.structures;
  ASSERT_GT(s.size(), 10u);
  std::size_t compared = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const geom::point c{0, 0};
    const std::size_t other = (i + 1) % s.size();
    for (const auto& [word, rotation, mirrored] : {std::tuple{other, 37.0, false}, std::tuple{i, 0.3, false}, std::tuple{i, 181.0, true}}) {
      const auto placed = reconstruct::place(s[word].shape, {c, c, rotation, mirrored});
      const auto ours = reconstruct::hausdorff_distance(s[i].shape, placed);
      ASSERT_TRUE(ours.has_value()) << s[i].source_fid;
      const double theirs = geos_hausdorff(b.geos, s[i].shape, placed);
      EXPECT_NEAR(*ours, theirs, 1e-9 * std::max(1.0, theirs)) << "structure " << s[i].source_fid << " against " << s[word].source_fid;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 3 * s.size());
}

TEST(Placement, HausdorffEqualsGeosOnBubenecPlots) { expect_same_as_geos({sample_data("bubenec.gpkg"), "plots"}); }

TEST(Placement, HausdorffEqualsGeosOnTenerifeParcels) { expect_same_as_geos({sample_data("tenerife.gpkg"), "parcels"}); }

TEST(Placement, HausdorffSeesHoles) {
  // A 10 m square with a 4 m hole in its middle against the same square filled: the hole's
  // boundary is 3 m from the outer one.
  const auto square = [](double lo, double hi) {
    return std::vector<geom::point>{{lo, lo}, {hi, lo}, {hi, hi}, {lo, hi}, {lo, lo}};
  };
  const geom::local_shape holed{{square(0, 10), {square(3, 7)}}};
  const geom::local_shape filled{{square(0, 10), {}}};
  EXPECT_NEAR(*reconstruct::hausdorff_distance(holed, filled), 3.0, 1e-12);
  EXPECT_NEAR(*reconstruct::hausdorff_distance(filled, holed), 3.0, 1e-12);
  geom::geos_context geos;
  EXPECT_NEAR(*reconstruct::hausdorff_distance(holed, filled), geos_hausdorff(geos, holed, filled), 1e-12);
  EXPECT_FALSE(reconstruct::hausdorff_distance(holed, {}).has_value());
}

}  // namespace
}  // namespace urbandict
