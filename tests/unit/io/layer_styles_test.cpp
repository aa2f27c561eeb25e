// The default QGIS styles the writer stores in every output (the layer_styles table QGIS reads),
// checked with SQLite on real GeoPackage and SpatiaLite files. tests/qgis/pyqgis_test.py proves
// QGIS applies them when a layer is opened by hand.
#include <gtest/gtest.h>

#include <sqlite3.h>

#include <filesystem>
#include <map>

#include <nlohmann/json.hpp>
#include <ogr_geometry.h>

#include "core/error.hpp"
#include "io/layer_styles.hpp"
#include "io/layer_writer.hpp"
#include "request/schemas.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

// A row of layer `name` with its first values given and the rest of its declared fields null:
// the writer takes only rows of one value per field of layers.json.
io::output_row row_of(const std::string& name, std::vector<io::field_value> first, std::vector<unsigned char> wkb) {
  static const nlohmann::json layers = nlohmann::json::parse(request::embedded_schema("layers.json"))["layers"];
  first.resize(layers.at(name).at("fields").size());
  return {std::move(first), std::move(wkb)};
}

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
      out.write_layer("structures", {row_of("structures", {std::int64_t{1}}, square_wkb())});
      out.write_layer("dictionary", {row_of("dictionary", {std::int64_t{1}}, square_wkb())});
      out.write_layer("class_tree", {row_of("class_tree", {std::int64_t{1}}, {})});  // an attribute table: no style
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
      EXPECT_NE(row.sld.find("<se:Name>" + std::string(name) + "</se:Name>"), std::string::npos);
    }
    EXPECT_NE(rows.at("structures").qml.find("type=\"singleSymbol\""), std::string::npos);
    EXPECT_NE(rows.at("dictionary").qml.find("type=\"categorizedSymbol\""), std::string::npos);
    EXPECT_NE(rows.at("structures").qml.find("value=\"241,230,210,255\""), std::string::npos);
    EXPECT_NE(rows.at("structures").qml.find("<Option name=\"active\" type=\"bool\" value=\"false\"/>"), std::string::npos);
  }
}

// The values of attribute `name` of every element `element` of `qml`, in document order.
std::vector<std::string> attribute_values(const std::string& qml, const std::string& element, const std::string& name) {
  std::vector<std::string> values;
  for (std::size_t at = qml.find("<" + element + " "); at != std::string::npos; at = qml.find("<" + element + " ", at + 1)) {
    const std::size_t end = qml.find('>', at);
    const std::size_t key = qml.find(" " + name + "=\"", at);
    if (key == std::string::npos || key > end) continue;
    const std::size_t open = key + name.size() + 3;
    values.push_back(qml.substr(open, qml.find('"', open) - open));
  }
  return values;
}

TEST(LayerStyles, WordsAreCategorisedByUseAndSitesGraduatedByRankPerResult) {
  // 14 words, word w used by 20 - w instances: the 12 most used get a class each, the most
  // used first, then "other words"; the dictionary is labelled by word_id. Ranks 1..7 fall in
  // 5 classes of equal width, the darkest first.
  const std::string path = test::scratch_dir("styles-classes") + "/out.gpkg";
  {
    io::output_dataset out(path, false, {}, utm_33n);
    std::vector<io::output_row> instances, words, sites;
    for (std::int64_t w = 1; w <= 14; ++w) {
      words.push_back(row_of("dictionary", {w}, square_wkb()));
      for (std::int64_t i = 0; i < 20 - w; ++i)
        instances.push_back(row_of("instances", {std::int64_t{1}, std::int64_t{1}, std::monostate{}, w}, square_wkb()));
    }
    for (std::int64_t rank = 1; rank <= 7; ++rank) sites.push_back(row_of("acquisition_sites", {rank}, square_wkb()));
    out.write_layer("dictionary", words);
    out.write_layer("instances", instances);
    out.write_layer("acquisition_sites", sites);
    out.commit();
  }
  const auto rows = stored_styles(path);
  std::vector<std::string> expected;
  for (int w = 1; w <= 12; ++w) expected.push_back(std::to_string(w));
  expected.push_back("");
  for (const char* name : {"dictionary", "instances"}) {
    const std::string& qml = rows.at(name).qml;
    EXPECT_NE(qml.find("<renderer-v2 type=\"categorizedSymbol\" attr=\"word_id\""), std::string::npos) << name;
    EXPECT_EQ(attribute_values(qml, "category", "value"), expected) << name;
    const auto labels = attribute_values(qml, "category", "label");
    ASSERT_EQ(labels.size(), 13u);
    EXPECT_EQ(labels.front(), "word 1");
    EXPECT_EQ(labels.back(), "other words");
    EXPECT_EQ(attribute_values(qml, "symbol", "name").size(), 13u) << "one symbol per class";
    EXPECT_EQ(qml.find("{{"), std::string::npos);
  }
  // The word's class has the word's golden-angle colour (#56d179 for word 1), at the layer's alpha.
  EXPECT_NE(rows.at("dictionary").qml.find("value=\"86,209,121,255\""), std::string::npos);
  EXPECT_NE(rows.at("instances").qml.find("value=\"86,209,121,170\""), std::string::npos);
  EXPECT_NE(rows.at("dictionary").qml.find("labelsEnabled=\"1\""), std::string::npos);
  EXPECT_NE(rows.at("dictionary").qml.find("<text-style fieldName=\"word_id\""), std::string::npos);
  EXPECT_EQ(rows.at("instances").qml.find("<labeling"), std::string::npos) << "thousands of instances are not labelled";
  const std::string& sites = rows.at("acquisition_sites").qml;
  EXPECT_NE(sites.find("<renderer-v2 type=\"graduatedSymbol\" attr=\"rank\""), std::string::npos);
  EXPECT_EQ(attribute_values(sites, "range", "label"),
            (std::vector<std::string>{"rank 1", "rank 2", "rank 3\u20134", "rank 5", "rank 6\u20137"}));
  EXPECT_EQ(attribute_values(sites, "range", "lower").front(), "0.5");
  EXPECT_EQ(attribute_values(sites, "range", "upper").back(), "7.5");
  EXPECT_NE(sites.find("value=\"189,0,38,200\""), std::string::npos) << "rank 1 in the darkest red";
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

// A row that disagrees with layers.json is a bug of its builder, said as one (an internal
// error naming the layer and row), never a feature written with fields or geometry missing;
// and no output is left.
TEST(LayerWriter, RowsThatDisagreeWithTheSchemaAreRefused) {
  const std::string dir = test::scratch_dir("rows");
  for (const auto& rows : {std::vector<io::output_row>{{{std::int64_t{1}}, square_wkb()}},
                           std::vector<io::output_row>{row_of("dictionary", {std::int64_t{1}}, {0x01, 0x03, 0x00})}}) {
    const std::string path = dir + "/out.gpkg";
    try {
      io::output_dataset out(path, false, {}, utm_33n);
      out.write_layer("dictionary", rows);
      ADD_FAILURE() << "a bad row was written";
    } catch (const error& e) {
      EXPECT_EQ(e.code(), status::internal);
      EXPECT_NE(std::string(e.what()).find("layer 'dictionary', row 1: "), std::string::npos) << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(path));
  }
}

// Rows are filled by field name: a name layers.json does not declare, a field set twice or one
// left unset is the builder's bug, said with the layer and the field; a full row comes out in
// the schema's order whatever order its fields were set in, and the builder is ready again.
TEST(LayerWriter, RowsAreFilledByNameAndCompletely) {
  auto internal_error = [](auto&& f) -> std::string {
    try {
      f();
    } catch (const error& e) {
      EXPECT_EQ(e.code(), status::internal);
      return e.what();
    }
    ADD_FAILURE() << "no error";
    return {};
  };
  EXPECT_NE(internal_error([] { io::row_builder("no_such_layer"); }).find("layer 'no_such_layer' is not declared"), std::string::npos);
  io::row_builder row("run");
  EXPECT_NE(internal_error([&] { row.set("keys", std::string("a")); }).find("layer 'run' has no field 'keys'"), std::string::npos);
  row.set("value", std::string("v"));
  EXPECT_NE(internal_error([&] { row.take(); }).find("field 'key' left unset"), std::string::npos);
  io::row_builder twice("run");
  twice.set("key", std::string("k"));
  EXPECT_NE(internal_error([&] { twice.set("key", std::string("k")); }).find("field 'key' set twice"), std::string::npos);

  io::row_builder steps("steps");
  const io::output_row out = steps.set("clustering_benefit", 2.0)
                                 .set("step", std::int64_t{1})
                                 .set("kind", std::string("merge"))
                                 .set("cost", 0.5)
                                 .set("queue_key", 0.25)
                                 .set("words", std::int64_t{3})
                                 .set("clusters", std::int64_t{4})
                                 .set("word_sites", std::monostate{})
                                 .set("mean_site_radius_m", 7.0)
                                 .set("instancing_benefit", 1.5)
                                 .take();
  const std::vector<io::field_value> expected{std::int64_t{1}, std::string("merge"), 0.5, 0.25, std::int64_t{3}, std::int64_t{4},
                                              std::monostate{}, 7.0, 1.5, 2.0};
  EXPECT_EQ(out.fields, expected);
  EXPECT_NE(internal_error([&] { steps.take(); }).find("field 'step' left unset"), std::string::npos) << "the builder kept the last row";
}

}  // namespace
}  // namespace urbandict
