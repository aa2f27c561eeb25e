// The export module's own rules: the CRS of the 3D formats, the Shapefile names of every
// declared field, and outputs that appear whole or not at all.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <nlohmann/json.hpp>
#include <ogr_spatialref.h>

#include "core/error.hpp"
#include "core/version.hpp"
#include "export/city_model.hpp"
#include "export/staged_output.hpp"
#include "export/vector_export.hpp"
#include "request/schemas.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

namespace fs = std::filesystem;

std::string wkt_of_epsg(int code) {
  OGRSpatialReference srs;
  EXPECT_EQ(srs.importFromEPSG(code), OGRERR_NONE);
  char* text = nullptr;
  srs.exportToWkt(&text);
  std::string wkt = text;
  CPLFree(text);
  return wkt;
}

TEST(ExportCrs, KeepsAProjectedCrsInTrueMetresElseTakesTheUtmZone) {
  // Tenerife in UTM 28N: kept.
  const auto utm = exporting::choose_export_crs(wkt_of_epsg(32628), {358800, 3124100});
  EXPECT_TRUE(utm.from_result);
  EXPECT_EQ(utm.authority, "EPSG:32628");
  // Bubeneč in Web Mercator (scale 1.56 at 50.1 N): UTM 33N.
  const auto mercator = exporting::choose_export_crs(wkt_of_epsg(3857), {1603300, 6464100});
  EXPECT_FALSE(mercator.from_result);
  EXPECT_EQ(mercator.authority, "EPSG:32633");
  EXPECT_NE(mercator.reason.find("1.55"), std::string::npos) << mercator.reason;
  EXPECT_EQ(mercator.uri, "https://www.opengis.net/def/crs/EPSG/0/32633");
  // Longitude/latitude (x = longitude with the GIS axis order), north and south.
  EXPECT_EQ(exporting::choose_export_crs(wkt_of_epsg(4326), {-77.05, 38.8}).authority, "EPSG:32618");
  EXPECT_EQ(exporting::choose_export_crs(wkt_of_epsg(4326), {151.2, -33.9}).authority, "EPSG:32756");
  // US survey feet (Alexandria's EPSG:2283): not metres.
  const auto feet = exporting::choose_export_crs(wkt_of_epsg(2283), {11790000, 7000000});
  EXPECT_FALSE(feet.from_result);
  EXPECT_EQ(feet.authority, "EPSG:32618");
}

TEST(ExportShapefile, EveryDeclaredFieldGetsAUniqueNameOfTenCharacters) {
  const auto layers = nlohmann::json::parse(request::embedded_schema("layers.json"))["layers"];
  for (const auto& [layer, declaration] : layers.items()) {
    std::vector<std::string> taken;
    for (const auto& field : declaration["fields"]) {
      const std::string name = exporting::shapefile_field_name(field["name"], taken);
      EXPECT_LE(name.size(), 10u) << layer << "." << field["name"];
      EXPECT_EQ(std::count(taken.begin(), taken.end(), name), 0) << layer << "." << field["name"] << " -> " << name;
      taken.push_back(name);
    }
  }
  EXPECT_EQ(exporting::shapefile_field_name("building_error_m", {}), "bldg_err_m");
  EXPECT_EQ(exporting::shapefile_field_name("word_id", {}), "word_id");
  // A name the table does not know is cut, and numbered when the cut is taken.
  EXPECT_EQ(exporting::shapefile_field_name("synthetic_error_m", {}), "synthetic_");
  EXPECT_EQ(exporting::shapefile_field_name("synthetic_error_m", {"synthetic_"}), "synthetic1");
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(ExportStaging, NothingAppearsWithoutCommitAndASetAppearsWhole) {
  const std::string dir = test::scratch_dir("staging");
  {
    exporting::staged_output out(dir + "/a.shp", false, false, {});
    std::ofstream(out.staged("a.dbf")) << "dbf";
    std::ofstream(out.staged_target()) << "shp";
  }  // no commit: an error or a cancel
  EXPECT_TRUE(fs::is_empty(dir));
  {
    exporting::staged_output out(dir + "/a.shp", false, false, {});
    std::ofstream(out.staged("a.dbf")) << "dbf";
    std::ofstream(out.staged_target()) << "shp";
    out.commit();
  }
  EXPECT_TRUE(fs::exists(dir + "/a.shp") && fs::exists(dir + "/a.dbf"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 2) << "the staging directory is gone";
  // An existing target needs overwrite. A directory of the user's is never written into; an
  // earlier export's directory, with overwrite, gets only the files the export writes, and a
  // file of the user's there stays, byte for byte.
  EXPECT_THROW(exporting::staged_output(dir + "/a.shp", false, false, {}), error);
  fs::create_directory(dir + "/users");
  std::ofstream(dir + "/users/old.csv") << "old";
  EXPECT_THROW(exporting::staged_output(dir + "/users", true, true, {}), error) << "a directory of the user's";
  {
    exporting::staged_output out(dir + "/layers", true, false, {});
    std::ofstream(out.staged("new.csv")) << "an earlier export";
    out.check_writable("new.csv");
    out.commit();
  }
  EXPECT_EQ(read_text(dir + "/layers/" + exporting::export_manifest_name), "{\n  \"about\": \"the files urbandict export wrote into this directory; "
            "a later export with --overwrite replaces only these\",\n  \"files\": [\n    \"new.csv\"\n  ],\n  \"written_by\": \"urbandict " +
            std::string(version_string()) + "\"\n}\n");
  std::ofstream(dir + "/layers/old.csv") << "old";
  EXPECT_THROW(exporting::staged_output(dir + "/layers", true, false, {}), error) << "an earlier export's directory needs overwrite";
  {
    exporting::staged_output out(dir + "/layers", true, true, {});
    EXPECT_THROW(out.check_writable("old.csv"), error) << "old.csv is the user's, not the export's";
    out.check_writable("new.csv");
    std::ofstream(out.staged("new.csv")) << "new";
    out.commit();
  }
  EXPECT_EQ(read_text(dir + "/layers/new.csv"), "new");
  EXPECT_EQ(read_text(dir + "/layers/old.csv"), "old");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir + "/layers"), fs::directory_iterator()), 3) << "no staging directory left";
  // The input itself, or a sidecar of it, is never a target.
  io::input_files inputs;
  inputs.add_file(dir + "/a.shp");
  EXPECT_THROW(exporting::staged_output(dir + "/a.shp", false, true, inputs), error);
  EXPECT_THROW(exporting::staged_output(dir + "/a.dbf", false, true, inputs), error);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace urbandict
