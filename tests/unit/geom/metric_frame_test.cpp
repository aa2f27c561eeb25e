// True metres: ground areas of real parcels whatever their CRS, checked against an independent
// computation (GeographicLib's geodesic polygon area of the lon/lat rings that GDAL wrote to
// the EPSG:4326 GeoJSON), and the same buildings measured alike in three CRSs.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include <GeographicLib/Geodesic.hpp>
#include <GeographicLib/PolygonArea.hpp>
#include <ogrsf_frmts.h>

#include "dictionary/sites.hpp"
#include "support/engine_support.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

// Geodesic area of every polygon of a lon/lat layer, keyed by its field `key`.
std::map<std::int64_t, double> geodesic_areas(const std::string& path, const char* key) {
  std::map<std::int64_t, double> areas;
  GDALDataset* ds = GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY);
  OGRLayer* layer = ds->GetLayer(0);
  for (auto& feature : *layer) {
    const OGRGeometry* g = feature->GetGeometryRef();
    if (g == nullptr || wkbFlatten(g->getGeometryType()) != wkbPolygon) continue;
    const auto* polygon = g->toPolygon();
    double total = 0;
    for (int r = 0; r < polygon->getNumInteriorRings() + 1; ++r) {
      const OGRLinearRing* ring = r == 0 ? polygon->getExteriorRing() : polygon->getInteriorRing(r - 1);
      GeographicLib::PolygonArea area(GeographicLib::Geodesic::WGS84());
      for (int i = 0; i + 1 < ring->getNumPoints(); ++i) area.AddPoint(ring->getY(i), ring->getX(i));
      double perimeter = 0, a = 0;
      area.Compute(false, true, perimeter, a);
      total += r == 0 ? std::abs(a) : -std::abs(a);
    }
    areas[feature->GetFieldAsInteger64(key)] = total;
  }
  GDALClose(ds);
  return areas;
}

TEST(MetricFrame, WebMercatorParcelsMeasureGroundSquareMetres) {
  test::built_structures b;
  test::build_structures(b, {test::sample_data("bubenec.gpkg"), "plots"}, {});
  const auto reference = geodesic_areas(test::test_data("bubenec_plots_4326.geojson"), "src_fid");
  ASSERT_GT(b.result.structures.size(), 400u);
  std::size_t compared = 0;
  double worst = 0;
  for (const auto& s : b.result.structures) {
    ASSERT_EQ(s.parcel_fids.size(), 1u);
    const auto it = reference.find(s.source_fid);
    if (it == reference.end()) continue;
    worst = std::max(worst, std::abs(s.area_m2 - it->second) / it->second);
    ++compared;
    // Web Mercator applies spherical formulas to ellipsoidal latitudes, so it is not conformal:
    // along a parallel k = w / cos(lat), along a meridian h = w^3 / ((1 - e2) cos(lat)), with
    // w = sqrt(1 - e2 sin2(lat)). The linear scale of areas, sqrt(h k), is about 1.558 here,
    // and the measured scale factor must agree with that closed form.
    const double lat = s.origin_lonlat.y * M_PI / 180.0, e2 = 0.00669437999014;
    const double w2 = 1 - e2 * std::sin(lat) * std::sin(lat);
    ASSERT_TRUE(s.scale_factor);
    EXPECT_NEAR(*s.scale_factor, w2 / (std::sqrt(1 - e2) * std::cos(lat)), 1e-3) << s.source_fid;
  }
  EXPECT_GT(compared, 400u);
  EXPECT_LT(worst, 0.001) << "worst relative area difference";  // the issue asks 0.5 %; we hold 0.1 %
}

TEST(MetricFrame, SameBuildingsSameMetresInGeographicUtmAndUsFeet) {
  test::built_structures geographic, utm, feet;
  test::build_structures(geographic, {}, {test::sample_data("alexandria.gpkg"), "buildings"});
  test::build_structures(utm, {}, {test::test_data("alexandria_buildings_26918.gpkg"), "buildings"});
  test::build_structures(feet, {}, {test::test_data("alexandria_buildings_ftus.shp"), ""});
  ASSERT_EQ(geographic.result.structures.size(), 84u);
  ASSERT_EQ(utm.result.structures.size(), 84u);
  ASSERT_EQ(feet.result.structures.size(), 84u);
  EXPECT_FALSE(geographic.result.structures[0].scale_factor);  // no linear scale in a geographic CRS
  ASSERT_TRUE(feet.result.structures[0].scale_factor);
  for (std::size_t i = 0; i < 84; ++i) {
    const double a = geographic.result.structures[i].area_m2;
    EXPECT_NEAR(utm.result.structures[i].area_m2, a, 0.001 * a) << i;
    EXPECT_NEAR(feet.result.structures[i].area_m2, a, 0.001 * a) << i;
    EXPECT_NEAR(utm.result.structures[i].perimeter_m, geographic.result.structures[i].perimeter_m, 0.001 * geographic.result.structures[i].perimeter_m);
    // US-feet coordinates: the projected area is (1/0.3048006)^2 = 10.76 times larger, and the
    // scale factor, units aside, is the state plane's own (within 1e-4 of 1 near its centre).
    double projected = 0;
    GEOSArea_r(feet.geos.handle(), feet.result.structures[i].geometry.get(), &projected);
    EXPECT_NEAR(projected / a, 10.7639, 0.02);
    EXPECT_NEAR(*feet.result.structures[i].scale_factor, *utm.result.structures[i].scale_factor, 1e-3);
  }
}

TEST(MetricFrame, LocalShapesAreInGroundMetresAroundTheCentroid) {
  test::built_structures b;
  test::build_structures(b, {test::sample_data("bubenec.gpkg"), "plots"}, {});
  for (const auto& s : b.result.structures) {
    // Shoelace area of the local frame's rings equals the geodesic area.
    double area = 0, cx = 0, cy = 0;
    for (const auto& polygon : s.shape) {
      auto ring_area = [](const std::vector<geom::point>& r, double& mx, double& my) {
        double a = 0;
        for (std::size_t i = 0; i + 1 < r.size(); ++i) {
          const double cross = r[i].x * r[i + 1].y - r[i + 1].x * r[i].y;
          a += cross;
          mx += (r[i].x + r[i + 1].x) * cross;
          my += (r[i].y + r[i + 1].y) * cross;
        }
        return a / 2;
      };
      double sx = 0, sy = 0;
      const double shell = ring_area(polygon.shell, sx, sy);
      area += std::abs(shell);
      cx += shell < 0 ? -sx : sx;
      cy += shell < 0 ? -sy : sy;
      for (const auto& hole : polygon.holes) {
        double hx = 0, hy = 0;
        const double h = ring_area(hole, hx, hy);
        area -= std::abs(h);
        cx -= h < 0 ? -hx : hx;
        cy -= h < 0 ? -hy : hy;
      }
    }
    EXPECT_NEAR(area, s.area_m2, 1e-4 * s.area_m2 + 1e-6) << s.source_fid;
    cx /= 6 * area;
    cy /= 6 * area;
    const double radius = std::sqrt(s.area_m2);
    EXPECT_LT(std::hypot(cx, cy), 0.01 * radius + 0.01) << "frame origin is the centroid, fid " << s.source_fid;
  }
}

// The layer's x axis in the local frame at Prague: the grid convergence of UTM 33N west of its
// central meridian (15 E), (lon - 15) sin(lat) to first order; none in Web Mercator and lon/lat,
// where the x axis is east everywhere.
TEST(MetricFrame, LayerAxisTurnIsTheGridConvergence) {
  geom::proj_context proj;
  auto frame_of = [&](int epsg) {
    OGRSpatialReference srs;
    EXPECT_EQ(srs.importFromEPSG(epsg), OGRERR_NONE);
    char* wkt = nullptr;
    srs.exportToWkt(&wkt, nullptr);
    const std::string text = wkt;
    CPLFree(wkt);
    return geom::metric_frame(proj, text, "EPSG:" + std::to_string(epsg));
  };
  const double lon = 14.4337, lat = 50.1228;
  const double expected = -(lon - 15.0) * std::sin(lat * M_PI / 180.0);
  EXPECT_NEAR(geom::layer_axis_turn(frame_of(32633), lon, lat) * 180 / M_PI, expected, 0.01);
  EXPECT_NEAR(geom::layer_axis_turn(frame_of(3857), lon, lat), 0.0, 1e-9);
  EXPECT_NEAR(geom::layer_axis_turn(frame_of(4326), lon, lat), 0.0, 1e-9);
  EXPECT_NEAR(geom::layer_axis_turn(frame_of(32633), 15.0, lat), 0.0, 1e-6);
}


// On the antimeridian, in lon/lat: a square of 20 m laid out about a centre at 179.9999 E comes
// back with every vertex on the centre's side (past 180, not at -179.9998), and two structures
// either side of the line, wrapped into [-180, 180], are sites 71.6 m apart (0.001 degrees at
// 50 N), as they are on the ground, not half the world.
TEST(MetricFrame, TheAntimeridianIsCrossedNotWrapped) {
  geom::proj_context proj;
  OGRSpatialReference srs;
  ASSERT_EQ(srs.importFromEPSG(4326), OGRERR_NONE);
  char* wkt = nullptr;
  srs.exportToWkt(&wkt, nullptr);
  const geom::metric_frame frame(proj, wkt, "EPSG:4326");
  CPLFree(wkt);
  const geom::local_shape square = {geom::local_polygon{{{-10, -10}, {10, -10}, {10, 10}, {-10, 10}, {-10, -10}}, {}}};
  for (const double lon0 : {179.9999, -179.9999}) {
    const auto rings = geom::from_local(frame, square, lon0, 50.0);
    ASSERT_EQ(rings.size(), 1u);
    for (const double lon : rings[0].lon) EXPECT_LT(std::abs(lon - lon0), 0.001) << lon0 << ": a vertex at " << lon;
  }
  std::vector<geom::structure> structures(2);
  structures[0].origin_lonlat = {179.9995, 50.0};
  structures[1].origin_lonlat = {-179.9995, 50.0};
  const std::vector<similarity::signature> signatures(2);
  const auto sites = dictionary::layer_sites(frame, structures, signatures);
  EXPECT_NEAR(std::hypot(sites[0].x - sites[1].x, sites[0].y - sites[1].y), 71.6, 0.5);
}

}  // namespace
}  // namespace urbandict
