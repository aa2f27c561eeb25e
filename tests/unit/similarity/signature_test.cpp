// Boundary signatures in ground metres whatever the CRS, and the height term fed by real
// height and floor fields.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include <ogrsf_frmts.h>

#include "similarity/align.hpp"
#include "similarity/signature.hpp"
#include "support/engine_support.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

// Reprojects a layer with GDAL into a scratch GeoPackage (EPSG code given).
std::string reprojected(const std::string& dir, const std::string& src, int epsg) {
  GDALDataset* in = GDALDataset::Open(src.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY);
  OGRLayer* layer = in->GetLayer(0);
  OGRSpatialReference target;
  target.importFromEPSG(epsg);
  target.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  std::unique_ptr<OGRCoordinateTransformation> ct(OGRCreateCoordinateTransformation(layer->GetSpatialRef(), &target));
  const std::string path = dir + "/reprojected_" + std::to_string(epsg) + ".gpkg";
  GDALDataset* out = GetGDALDriverManager()->GetDriverByName("GPKG")->Create(path.c_str(), 0, 0, 0, GDT_Unknown, nullptr);
  OGRLayer* dst = out->CreateLayer("buildings", &target, wkbMultiPolygon, nullptr);
  for (auto& f : *layer) {
    std::unique_ptr<OGRGeometry> g(f->GetGeometryRef()->clone());
    EXPECT_EQ(g->transform(ct.get()), OGRERR_NONE);
    OGRFeature copy(dst->GetLayerDefn());
    copy.SetGeometry(g.get());
    copy.SetFID(f->GetFID());
    EXPECT_EQ(dst->CreateFeature(&copy), OGRERR_NONE);
  }
  GDALClose(out);
  GDALClose(in);
  return path;
}

// Every ray of every structure's signature, from the edges' angular spans, is the one ray's
// definition to the bit: on real parcels and buildings (holes and multipolygons included), from
// the centroid, from a vertex and from a point on an edge (where the span test gives way).
TEST(Signature, AllRaysEqualOneRayAtATime) {
  std::size_t rays = 0;
  for (const auto& [file, layer] : {std::pair{"bubenec.gpkg", "plots"}, std::pair{"bubenec.gpkg", "buildings"},
                                    std::pair{"tenerife.gpkg", "parcels"}, std::pair{"alexandria.gpkg", "buildings"}}) {
    test::built_structures b;
    test::build_structures(b, {test::sample_data(file), layer}, {});
    ASSERT_FALSE(b.result.structures.empty()) << file;
    for (const auto& s : b.result.structures) {
      const auto& shell = s.shape.front().shell;
      const geom::point on_edge{0.5 * (shell[0].x + shell[1].x), 0.5 * (shell[0].y + shell[1].y)};
      for (const geom::point origin : {similarity::area_centroid(s.shape), shell[1], on_edge})
        for (const std::size_t n : {std::size_t{512}, std::size_t{64}}) {
          std::vector<double> all;
          similarity::farthest_crossings(s.shape, origin, n, all);
          ASSERT_EQ(all.size(), n);
          for (std::size_t j = 0; j < n; ++j) {
            const double one = similarity::farthest_crossing(s.shape, origin, 2 * M_PI * static_cast<double>(j) / static_cast<double>(n));
            ASSERT_EQ(all[j], one) << file << " structure " << s.source_fid << " ray " << j << " of " << n;
          }
          rays += n;
        }
    }
  }
  EXPECT_GT(rays, 1000000u);
}

// The largest parcel ray, which the sites and the image patches read after the build has
// released the rays: the largest of them, to the bit, and still there once they are gone.
TEST(Signature, LargestRayOutlivesTheRays) {
  test::built_structures b;
  test::build_structures(b, {test::sample_data("bubenec.gpkg"), "plots"}, {});
  ASSERT_FALSE(b.result.structures.empty());
  for (const auto& s : b.result.structures) {
    similarity::signature sig = similarity::boundary_signature(s, 64, 8);
    ASSERT_FALSE(sig.parcel_radius.empty());
    const double largest = *std::max_element(sig.parcel_radius.begin(), sig.parcel_radius.end());
    EXPECT_EQ(sig.max_radius, largest) << s.id;
    EXPECT_GT(sig.max_radius, sig.mean_radius) << s.id;
    similarity::release_rays(sig);
    EXPECT_TRUE(sig.parcel_radius.empty() && sig.building_radius.empty());
    EXPECT_EQ(sig.max_radius, largest) << s.id;
  }
}

TEST(Signature, SameBuildingSameSignatureInEveryCrs) {
  const std::string dir = test::scratch_dir("units");
  struct source { std::string path, layer; };
  const std::vector<source> sources = {
      {test::sample_data("alexandria.gpkg"), "buildings"},              // EPSG:4326 lon/lat
      {test::test_data("alexandria_buildings_26918.gpkg"), "buildings"},  // UTM 18N metres
      {test::test_data("alexandria_buildings_ftus.shp"), ""},            // Virginia North, US survey feet
      {reprojected(dir, test::test_data("alexandria_buildings_26918.gpkg"), 3857), "buildings"},  // Web Mercator
  };
  std::vector<std::unique_ptr<test::built_structures>> built;
  for (const auto& s : sources) {
    built.push_back(std::make_unique<test::built_structures>());
    test::build_structures(*built.back(), {}, {s.path, s.layer});
    ASSERT_EQ(built.back()->result.structures.size(), 84u) << s.path;
  }
  double worst = 0;
  for (std::size_t i = 0; i < 84; ++i) {
    const auto reference = similarity::boundary_signature(built[0]->result.structures[i], 64);
    for (std::size_t c = 1; c < built.size(); ++c) {
      const auto other = similarity::boundary_signature(built[c]->result.structures[i], 64);
      for (std::size_t j = 0; j < reference.parcel_radius.size(); ++j)
        worst = std::max(worst, std::abs(reference.parcel_radius[j] - other.parcel_radius[j]) / reference.mean_radius);
    }
  }
  EXPECT_LT(worst, 0.005) << "largest ray difference relative to the mean radius";
  std::filesystem::remove_all(dir);
}

TEST(Signature, BuildingChannelSeesPlacementOnTheLot) {
  test::built_structures b;
  test::build_structures(b, {test::sample_data("bubenec.gpkg"), "plots"}, {test::sample_data("bubenec.gpkg"), "buildings"});
  std::size_t with = 0, rays = 0, beyond = 0;
  for (const auto& s : b.result.structures) {
    const auto sig = similarity::boundary_signature(s, 64);
    double building_max = 0;
    for (float r : sig.building_radius) building_max = std::max(building_max, static_cast<double>(r));
    if (s.building_fids.empty()) {
      EXPECT_EQ(building_max, 0.0);
      continue;
    }
    ++with;
    EXPECT_GT(building_max, 0.0) << s.source_fid;
    // A building lies on its lot: its rays rarely reach beyond the parcel's own (a few real
    // buildings overhang their home parcel a little).
    for (std::size_t j = 0; j < sig.building_radius.size(); ++j) {
      ++rays;
      beyond += sig.building_radius[j] > sig.parcel_radius[j] * 1.05 + 0.5 ? 1 : 0;
    }
  }
  EXPECT_GT(with, 100u);
  EXPECT_LT(static_cast<double>(beyond), 0.01 * static_cast<double>(rays)) << beyond << " of " << rays;
}

TEST(Signature, HeightsReachTheHeightTerm) {
  similarity::compare_options options;
  options.height_weight = 1.0;
  for (const auto& [buildings, field, per_unit] : std::vector<std::tuple<std::string, std::string, double>>{
           {test::sample_data("alexandria.gpkg"), "HEIGHT", 1.0}, {test::sample_data("tenerife.gpkg"), "floors", 3.0}}) {
    geom::assembly_options assembly;
    assembly.height_per_unit = per_unit;
    test::built_structures b;
    test::build_structures(b, {}, {buildings, "buildings", field}, assembly);
    std::vector<similarity::signature> sigs;
    for (const auto& s : b.result.structures) sigs.push_back(similarity::boundary_signature(s, 64));
    std::size_t checked = 0;
    for (std::size_t i = 0; i + 1 < sigs.size(); ++i) {
      if (!sigs[i].height_m || !sigs[i + 1].height_m) continue;
      const auto c = similarity::compare(similarity::prepare(sigs[i]), similarity::prepare(sigs[i + 1]), options);
      EXPECT_NEAR(c.height_term, std::abs(*sigs[i].height_m - *sigs[i + 1].height_m), 1e-9);
      EXPECT_NEAR(c.distance, c.parcel_term + c.height_term, 1e-6 * (1 + c.distance));
      ++checked;
    }
    EXPECT_GT(checked, 40u) << buildings;
  }
}

}  // namespace
}  // namespace urbandict
