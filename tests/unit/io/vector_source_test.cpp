// Reading polygon layers from real files of every kind OGR opens, read-only, and the clear
// errors for sources that cannot be used.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>

#include "core/error.hpp"
#include "io/vector_source.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

using test::sample_data;
using test::test_data;

io::vector_layer read(const std::string& path, const std::string& layer, io::read_options options = {}) {
  return io::read_vector_layer("parcels", request::vector_source{path, layer}, options, progress());
}

// The message of the error reading raises, checked for its status.
std::string error_reading(const std::string& path, const std::string& layer, status expected, io::read_options options = {}) {
  try {
    read(path, layer, options);
  } catch (const error& e) {
    EXPECT_EQ(e.code(), expected) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "reading " << path << " did not fail";
  return "";
}

TEST(VectorSource, ReadsEveryFormatOfTheSampleData) {
  struct expected_layer { std::string path, layer, driver; std::size_t features; std::string authority; };
  const std::vector<expected_layer> cases = {
      {sample_data("bubenec.gpkg"), "plots", "GPKG", 407, "EPSG:3857"},
      {test_data("alexandria_buildings_ftus.shp"), "", "ESRI Shapefile", 84, "EPSG:2283"},
      {test_data("bubenec_plots_4326.geojson"), "", "GeoJSON", 407, "EPSG:4326"},
      {test_data("tenerife_parcels.fgb"), "", "FlatGeobuf", 186, "EPSG:32628"},
      {test_data("tenerife_parcels.sqlite"), "tenerife_parcels", "SQLite", 186, "EPSG:32628"},
  };
  for (const auto& c : cases) {
    const auto layer = read(c.path, c.layer);
    EXPECT_EQ(layer.driver, c.driver) << c.path;
    EXPECT_EQ(layer.features.size(), c.features) << c.path;
    EXPECT_EQ(layer.crs.authority, c.authority) << c.path;
    EXPECT_FALSE(layer.files.empty()) << c.path;
    for (const auto& f : layer.files) EXPECT_EQ(f.sha256.size(), 64u);
  }
}

TEST(VectorSource, UsFeetCrsReportsItsUnit) {
  const auto layer = read(test_data("alexandria_buildings_ftus.shp"), "");
  EXPECT_EQ(layer.crs.kind, "projected");
  EXPECT_NE(layer.crs.linear_unit.find("US survey foot"), std::string::npos) << layer.crs.linear_unit;
  ASSERT_TRUE(layer.crs.unit_to_metre);
  EXPECT_NEAR(*layer.crs.unit_to_metre, 1200.0 / 3937.0, 1e-12);
  EXPECT_EQ(layer.files.size(), 5u);  // .shp .shx .dbf .prj .cpg: every file is fingerprinted
}

TEST(VectorSource, GmlWithPolygonTemplate) {
  // GDAL reads a GML through the .gfs beside it when that is newer: copy both in that order.
  const std::string dir = test::scratch_dir("gml");
  std::filesystem::copy_file(test_data("otterlo_perceel.gml"), dir + "/perceel.gml");
  std::filesystem::copy_file(test_data("otterlo_perceel_polygons.gfs"), dir + "/perceel.gfs");
  const auto layer = read(dir + "/perceel.gml", "Perceel");
  EXPECT_EQ(layer.driver, "GML");
  EXPECT_EQ(layer.features.size(), 11u);
  EXPECT_EQ(layer.crs.authority, "EPSG:28992");
  for (const auto& f : layer.features) EXPECT_FALSE(f.wkb.empty());
  std::filesystem::remove_all(dir);
}

TEST(VectorSource, GmlWhosePublishedTemplateExposesOnlyPoints) {
  const auto message = error_reading(test_data("otterlo_perceel.gml"), "Perceel", status::input_invalid);
  EXPECT_NE(message.find("holds Point geometries; parcels must be polygons"), std::string::npos) << message;
}

TEST(VectorSource, ReadsHeightsAndTransformsIntoTheTarget) {
  io::read_options options;
  options.numeric_field = "HEIGHT";
  const auto geographic = read(sample_data("alexandria.gpkg"), "buildings", options);
  std::size_t with_height = 0;
  for (const auto& f : geographic.features) with_height += f.value ? 1 : 0;
  EXPECT_EQ(with_height, 82u);  // two of the 84 buildings have no HEIGHT
  const auto utm = read(test_data("alexandria_buildings_26918.gpkg"), "buildings");
  options.target = &utm.crs;
  const auto moved = read(sample_data("alexandria.gpkg"), "buildings", options);
  ASSERT_EQ(moved.features.size(), 84u);
  EXPECT_EQ(moved.crs.authority, "EPSG:4326");  // the layer's own CRS is still reported
  // Coordinates now in metres of UTM 18N: eastings around 321 km.
  const auto& wkb = moved.features.front().wkb;
  ASSERT_GT(wkb.size(), 30u);
  double x = 0;
  std::memcpy(&x, wkb.data() + 22, sizeof x);  // MultiPolygon header 9, Polygon header 5, ring count 4, point count 4
  EXPECT_GT(x, 320000);
  EXPECT_LT(x, 323000);
}

TEST(VectorSource, ClearErrors) {
  EXPECT_NE(error_reading(test_data("nowhere.gpkg"), "", status::input_open).find("'" + test_data("nowhere.gpkg") + "' does not exist"), std::string::npos);
  const auto no_layer = error_reading(sample_data("bubenec.gpkg"), "streets", status::input_open);
  EXPECT_NE(no_layer.find("has no layer 'streets' (its layers: 'plots', 'buildings')"), std::string::npos) << no_layer;
  const auto several = error_reading(sample_data("bubenec.gpkg"), "", status::input_invalid);
  EXPECT_NE(several.find("has 2 layers"), std::string::npos) << several;
  const auto no_crs = error_reading(test_data("bad/plots_nocrs.shp"), "", status::input_invalid);
  EXPECT_NE(no_crs.find("declares no CRS"), std::string::npos) << no_crs;
  const auto points = error_reading(test_data("bad/plot_points.gpkg"), "points", status::input_invalid);
  EXPECT_NE(points.find("holds Point geometries"), std::string::npos) << points;
  const auto corrupt = error_reading(test_data("bad/corrupt.gpkg"), "", status::input_open);
  EXPECT_NE(corrupt.find("cannot be opened"), std::string::npos) << corrupt;
  const auto prose = error_reading(test_data("bad/not_a_dataset.gpkg"), "", status::input_open);
  EXPECT_NE(prose.find("cannot be opened"), std::string::npos) << prose;
  io::read_options options;
  options.numeric_field = "storeys";  // OGR matches field names without regard to case: HEIGHT = height
  const auto field = error_reading(sample_data("alexandria.gpkg"), "buildings", status::input_invalid, options);
  EXPECT_NE(field.find("has no field 'storeys' (its fields: 'HEIGHT', 'SQMETERS')"), std::string::npos) << field;
  options.numeric_field = "building";
  const auto text_field = error_reading(sample_data("atlanta.gpkg"), "buildings", status::input_invalid, options);
  EXPECT_NE(text_field.find("field 'building' is of type String, not a number"), std::string::npos) << text_field;
  options = {};
  options.assume_crs = "EPSG:nonsense";
  const auto bad_crs = error_reading(test_data("bad/plots_nocrs.shp"), "", status::bad_request, options);
  EXPECT_NE(bad_crs.find("parameters.assume_crs"), std::string::npos) << bad_crs;
}

TEST(VectorSource, AssumedCrsAndOddNames) {
  io::read_options options;
  options.assume_crs = "EPSG:3857";
  const auto layer = read(test_data("bad/plots_nocrs.shp"), "", options);
  EXPECT_EQ(layer.features.size(), 20u);
  EXPECT_TRUE(layer.crs.assumed);
  EXPECT_EQ(layer.crs.authority, "EPSG:3857");
  const auto odd = read(test_data("bad/odd_names.gpkg"), "plots \"quoted\" ; DROP TABLE x; \xc3\xa9");
  EXPECT_EQ(odd.features.size(), 5u);
}

TEST(VectorSource, InputsAreByteIdenticalAfterReading) {
  const auto before = test::digest_tree(URBANDICT_TEST_DATA);
  const auto sample_before = test::digest_tree(URBANDICT_SAMPLE_DATA);
  read(sample_data("bubenec.gpkg"), "plots");
  read(test_data("alexandria_buildings_ftus.shp"), "");
  read(test_data("tenerife_parcels.sqlite"), "tenerife_parcels");
  error_reading(test_data("bad/corrupt.gpkg"), "", status::input_open);
  EXPECT_EQ(before, test::digest_tree(URBANDICT_TEST_DATA));
  EXPECT_EQ(sample_before, test::digest_tree(URBANDICT_SAMPLE_DATA));
}

}  // namespace
}  // namespace urbandict
