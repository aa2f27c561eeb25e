// The default QGIS styles the writer stores in every output (the layer_styles table QGIS reads),
// checked with SQLite on real GeoPackage and SpatiaLite files. tests/qgis/pyqgis_test.py proves
// QGIS applies them when a layer is opened by hand.
#include <gtest/gtest.h>

#include <sqlite3.h>

#include <map>

#include <nlohmann/json.hpp>
#include <ogr_geometry.h>

#include "io/layer_styles.hpp"
#include "io/layer_writer.hpp"
#include "request/schemas.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

std::vector<unsigned char> square_wkb() {
  OGRPolygon square;
  OGRLinearRing ring;
  for (const auto& [x, y] : std::vector<std::pair<double, double>>{{0, 0}, {10, 0}, {10, 10}, {0, 10}, {0, 0}}) ring.addPoint(x, y);
  square.addRing(&ring);
  std::vector<unsigned char> wkb(square.WkbSize());
  square.exportToWkb(wkbNDR, wkb.data());
  return wkb;
}

const char* utm_33n = "PROJCS[\"WGS 84 / UTM zone 33N\",GEOGCS[\"WGS 84\",DATUM[\"WGS_1984\",SPHEROID[\"WGS 84\",6378137,298.257223563]],"
                      "PRIMEM[\"Greenwich\",0],UNIT[\"degree\",0.0174532925199433]],PROJECTION[\"Transverse_Mercator\"],"
                      "PARAMETER[\"latitude_of_origin\",0],PARAMETER[\"central_meridian\",15],PARAMETER[\"scale_factor\",0.9996],"
                      "PARAMETER[\"false_easting\",500000],PARAMETER[\"false_northing\",0],UNIT[\"metre\",1],AUTHORITY[\"EPSG\",\"32633\"]]";

struct style_row {
  std::string geometry_column, qml, sld;
  int defaults = 0;
};

// layer_styles rows by f_table_name.
std::map<std::string, style_row> stored_styles(const std::string& path) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* query = nullptr;
  std::map<std::string, style_row> rows;
  if (sqlite3_prepare_v2(db, "SELECT f_table_name, f_geometry_column, styleQML, styleSLD, useAsDefault, update_time FROM layer_styles", -1, &query,
                         nullptr) == SQLITE_OK) {
    while (sqlite3_step(query) == SQLITE_ROW) {
      auto text = [&](int i) { return std::string(reinterpret_cast<const char*>(sqlite3_column_text(query, i))); };
      auto& row = rows[text(0)];
      row.geometry_column = text(1);
      row.qml = text(2);
      row.sld = text(3);
      row.defaults += sqlite3_column_int(query, 4);
      EXPECT_EQ(text(5).substr(0, 10), "2000-01-01") << "update_time is fixed, so the bytes are the same run to run";
    }
  } else {
    ADD_FAILURE() << path << ": no layer_styles table: " << sqlite3_errmsg(db);
  }
  sqlite3_finalize(query);
  sqlite3_close(db);
  return rows;
}

TEST(LayerStyles, OneDefaultPerStyledLayerInGeoPackageAndSpatiaLite) {
  const std::string dir = test::scratch_dir("styles");
  for (const auto& [file, geometry_column] : std::vector<std::pair<std::string, std::string>>{{"out.gpkg", "geom"}, {"out.sqlite", "GEOMETRY"}}) {
    const std::string path = dir + "/" + file;
    {
      io::output_dataset out(path, false, {}, utm_33n);
      out.write_layer("structures", {{{std::int64_t{1}}, square_wkb()}});
      out.write_layer("dictionary", {{{std::int64_t{1}}, square_wkb()}});
      out.write_layer("class_tree", {{{std::int64_t{1}}, {}}});  // an attribute table: no style
      out.commit();
    }
    const auto rows = stored_styles(path);
    ASSERT_EQ(rows.size(), 2u) << file;
    for (const char* name : {"structures", "dictionary"}) {
      ASSERT_TRUE(rows.count(name)) << file << ": " << name;
      const auto& row = rows.at(name);
      EXPECT_EQ(row.defaults, 1) << name;
      // QGIS looks a layer's default up by table and geometry column, as the driver names it.
      EXPECT_EQ(row.geometry_column, geometry_column) << file;
      EXPECT_EQ(row.qml.find("{{"), std::string::npos) << "a placeholder left in the QML of " << name;
      EXPECT_NE(row.qml.find("type=\"singleSymbol\""), std::string::npos);
      EXPECT_NE(row.sld.find("<se:Name>" + std::string(name) + "</se:Name>"), std::string::npos);
    }
    EXPECT_NE(rows.at("dictionary").qml.find("color_hsva(floor(&quot;word_id&quot; * 137.508) % 360, 59, 82, 255)"), std::string::npos);
    EXPECT_NE(rows.at("structures").qml.find("value=\"241,230,210,255\""), std::string::npos);
    EXPECT_NE(rows.at("structures").qml.find("<Option name=\"active\" type=\"bool\" value=\"false\"/>"), std::string::npos);
  }
}

TEST(LayerStyles, EverySpatialLayerOfLayersJsonHasAStyleThatFillsItsTemplate) {
  // A new spatial output layer needs its entry in styles.json, or QGIS shows it in a random
  // colour; attribute tables need none.
  const auto layers = nlohmann::json::parse(request::embedded_schema("layers.json"))["layers"];
  std::size_t spatial = 0;
  for (const auto& [name, layer] : layers.items()) {
    if (layer["geometry"] == "None") continue;
    ++spatial;
    const auto style = io::default_style(name);
    ASSERT_TRUE(style) << "layer '" << name << "' of layers.json has no style: add it to schemas/v1/styles/styles.json";
    EXPECT_EQ(style->qml.find("{{"), std::string::npos) << name;
    EXPECT_EQ(style->sld.find("{{"), std::string::npos) << name;
  }
  EXPECT_GE(spatial, 6u);
  EXPECT_FALSE(io::default_style("steps"));
}

TEST(LayerStyles, IdColourIsTheColourQgisComputesFromTheExpression) {
  // What QGIS 3.22 evaluates color_hsva(floor(id * 137.508) % 360, 59, 82, 255) to.
  EXPECT_EQ(io::id_colour(1), "#56d179");
  EXPECT_EQ(io::id_colour(2), "#9e56d1");
  EXPECT_EQ(io::id_colour(3), "#d1c156");
  EXPECT_EQ(io::id_colour(5), "#d1569a");
  EXPECT_EQ(io::id_colour(7), "#5a56d1");
}

}  // namespace
}  // namespace urbandict
