// Structures from real parcels and buildings: each building on the parcel holding most of it,
// parcels joined by buildings that span them, heights from a field or floors, building-only
// structures, and buildings on no parcel reported.
#include <gtest/gtest.h>

#include <filesystem>
#include <set>

#include <ogrsf_frmts.h>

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

// Stowed, a structure's geometry is the one it was, to the bit: its WKB, its GEOS form parsed
// back, and a copy of it; and it holds no GEOS geometry any more.
TEST(Structures, StowedGeometryIsTheSameToTheBit) {
  test::built_structures b;
  test::build_structures(b, {sample_data("bubenec.gpkg"), "plots"}, {sample_data("bubenec.gpkg"), "buildings"});
  auto& structures = b.result.structures;
  ASSERT_FALSE(structures.empty());
  std::vector<std::vector<unsigned char>> before;
  for (const auto& s : structures) before.push_back(geom::to_wkb(b.geos, s.geometry.get()));
  geom::stow_geometries(b.geos, structures);
  for (std::size_t i = 0; i < structures.size(); ++i) {
    const auto& s = structures[i];
    EXPECT_EQ(s.geometry, nullptr);
    EXPECT_EQ(geom::geometry_wkb(b.geos, s), before[i]) << "structure " << s.id;
    geom::geometry_ptr parsed;
    const GEOSGeometry* g = geom::geometry_of(b.geos, s, parsed);
    ASSERT_NE(g, nullptr);
    EXPECT_EQ(g, parsed.get());
    EXPECT_EQ(geom::to_wkb(b.geos, g), before[i]);
    EXPECT_EQ(geom::to_wkb(b.geos, geom::geometry_copy(b.geos, s).get()), before[i]);
  }
}

// A building over two abutting real Bubenec plots (their union, shrunk by 1 m so it stays
// inside them) of comparable size, written to a scratch GeoPackage. Returns the two plot FIDs.
std::pair<std::int64_t, std::int64_t> write_spanning_building(const std::string& path) {
  GDALDataset* plots_ds = GDALDataset::Open(sample_data("bubenec.gpkg").c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY);
  OGRLayer* plots = plots_ds->GetLayerByName("plots");
  std::vector<std::pair<std::int64_t, std::unique_ptr<OGRGeometry>>> all;
  for (auto& f : *plots) all.emplace_back(f->GetFID(), f->GetGeometryRef()->clone());
  std::pair<std::int64_t, std::int64_t> pair{-1, -1};
  std::unique_ptr<OGRGeometry> building;
  for (std::size_t i = 0; i < all.size() && !building; ++i)
    for (std::size_t j = i + 1; j < all.size() && !building; ++j) {
      // Two plots of comparable size, so each holds well over building_share_min of the building.
      const double ai = all[i].second->toPolygon()->get_Area(), aj = all[j].second->toPolygon()->get_Area();
      if (std::min(ai, aj) < 0.3 * std::max(ai, aj) || !all[i].second->Touches(all[j].second.get())) continue;
      std::unique_ptr<OGRGeometry> shared(all[i].second->Intersection(all[j].second.get()));
      if (!shared || OGR_G_Length(OGRGeometry::ToHandle(shared.get())) < 20) continue;
      std::unique_ptr<OGRGeometry> both(all[i].second->Union(all[j].second.get()));
      building.reset(both->Buffer(-1.0));
      pair = {all[i].first, all[j].first};
    }
  GDALDriver* gpkg = GetGDALDriverManager()->GetDriverByName("GPKG");
  GDALDataset* out = gpkg->Create(path.c_str(), 0, 0, 0, GDT_Unknown, nullptr);
  OGRLayer* layer = out->CreateLayer("buildings", plots->GetSpatialRef(), wkbPolygon, nullptr);
  OGRFeature f(layer->GetLayerDefn());
  f.SetGeometry(building.get());
  EXPECT_EQ(layer->CreateFeature(&f), OGRERR_NONE);
  GDALClose(out);
  GDALClose(plots_ds);
  return pair;
}

TEST(Structures, BuildingsSpanningParcelsJoinThem) {
  const std::string dir = test::scratch_dir("span");
  const auto [first, second] = write_spanning_building(dir + "/span.gpkg");
  ASSERT_GE(first, 0) << "no two abutting plots found";
  geom::assembly_options strict, usual;
  strict.building_share_min = 1.0;  // only the home parcel: nothing joins
  test::built_structures a, b;
  test::build_structures(a, {sample_data("bubenec.gpkg"), "plots"}, {dir + "/span.gpkg", "buildings"}, strict);
  test::build_structures(b, {sample_data("bubenec.gpkg"), "plots"}, {dir + "/span.gpkg", "buildings"}, usual);
  for (const auto& s : a.result.structures) EXPECT_EQ(s.parcel_fids.size(), 1u);
  EXPECT_EQ(b.result.structures.size() + 1, a.result.structures.size());
  std::size_t joined = 0;
  for (const auto& s : b.result.structures) {
    if (s.parcel_fids.size() < 2) continue;
    ++joined;
    EXPECT_EQ(s.parcel_fids, (std::vector<std::int64_t>{std::min(first, second), std::max(first, second)}));
    EXPECT_EQ(s.source_fid, std::min(first, second));
    EXPECT_EQ(s.building_fids.size(), 1u);
    EXPECT_EQ(GEOSGeomTypeId_r(b.geos.handle(), s.geometry.get()), GEOS_MULTIPOLYGON);
  }
  EXPECT_EQ(joined, 1u);
  EXPECT_EQ(b.result.buildings_accepted, 1);
  std::filesystem::remove_all(dir);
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
  EXPECT_EQ(b.result.heights_missing, 2);  // two buildings have no HEIGHT
  for (const auto& s : b.result.structures) {
    if (!s.height_m) continue;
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
