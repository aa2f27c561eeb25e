// urbandict export on real results of the sample data: the 2D formats read back by OGR, the
// 3D formats checked by readers that are not ours (the CityJSON JSON Schema, the Khronos
// glTF-Validator, three.js) and placed onto the result's instance_buildings; outputs
// complete or absent, the same bytes each time.
#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <gdal_priv.h>
#include <nlohmann/json.hpp>
#include <ogrsf_frmts.h>

#include "support/cli.hpp"
#include "support/test_support.hpp"

namespace {

namespace fs = std::filesystem;
using urbandict::test::cli;
using urbandict::test::digest;
using urbandict::test::run_command;
using urbandict::test::sample_data;
using urbandict::test::shell_quote;

std::string tools(const std::string& name) { return std::string(URBANDICT_SOURCE_DIR) + "/tests/export/" + name; }

// Results built once for all tests: Tenerife with floors (UTM), Bubeneč without heights (Web
// Mercator), Alexandria's buildings alone with heights (longitude/latitude).
class Export : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    GDALAllRegister();
    dir = new std::string(urbandict::test::scratch_dir("export"));
    const std::string t = shell_quote(sample_data("tenerife.gpkg")), b = shell_quote(sample_data("bubenec.gpkg"));
    const auto ten = run_command(cli("build -q --parcels " + t + " --parcels-layer parcels --buildings " + t +
                                     " --buildings-layer buildings --floors-field floors --eps 2 --mirror -o " + shell_quote(tenerife())));
    ASSERT_EQ(ten.exit_code, 0) << ten.err;
    const auto bub = run_command(cli("build -q --parcels " + b + " --parcels-layer plots --buildings " + b +
                                     " --buildings-layer buildings --eps 3 --mirror -o " + shell_quote(bubenec())));
    ASSERT_EQ(bub.exit_code, 0) << bub.err;
    const auto alex = run_command(cli("build -q --buildings " + shell_quote(sample_data("alexandria.gpkg")) +
                                      " --height-field HEIGHT --eps 1 --mirror -o " + shell_quote(alexandria())));
    ASSERT_EQ(alex.exit_code, 0) << alex.err;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir);
    delete dir;
  }
  static std::string tenerife() { return *dir + "/tenerife.gpkg"; }
  static std::string bubenec() { return *dir + "/bubenec.gpkg"; }
  static std::string alexandria() { return *dir + "/alexandria.gpkg"; }
  static std::string* dir;

  static nlohmann::json export_json(const std::string& args) {
    const auto r = run_command(cli("export -q --json " + args));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return r.exit_code == 0 ? nlohmann::json::parse(r.out) : nlohmann::json::object();
  }
  static std::int64_t count(const std::string& path, const char* layer) {
    GDALDataset* ds = GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY);
    if (ds == nullptr) return -1;
    OGRLayer* l = layer != nullptr ? ds->GetLayerByName(layer) : ds->GetLayer(0);
    const std::int64_t n = l != nullptr ? l->GetFeatureCount() : -1;
    GDALClose(ds);
    return n;
  }
};
std::string* Export::dir = nullptr;

struct opened {
  GDALDataset* ds = nullptr;
  explicit opened(const std::string& path) : ds(GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY)) {}
  ~opened() {
    if (ds != nullptr) GDALClose(ds);
  }
};

TEST_F(Export, TwoDimensionalFormatsReadBackWithOgrKeepingCrsAndFields) {
  opened result(tenerife());
  ASSERT_NE(result.ds, nullptr);
  OGRLayer* dictionary = result.ds->GetLayerByName("dictionary");
  const std::int64_t words = dictionary->GetFeatureCount();
  ASSERT_GT(words, 10);
  // The members of word 3, to find again in every format.
  std::unique_ptr<OGRFeature> third(dictionary->GetFeature(3));
  const std::int64_t members = third->GetFieldAsInteger64("member_count");
  const double area = third->GetFieldAsDouble("area_m2");
  struct format_case {
    const char* format;
    const char* file;
    const char* members_field;
  };
  for (const auto& c : {format_case{"gpkg", "d.gpkg", "member_count"}, format_case{"shapefile", "d_shp.shp", "members"},
                        format_case{"geojson", "d_geojson.geojson", "member_count"}, format_case{"csv", "d_csv.csv", "member_count"}}) {
    // One stem each: a CSV's .prj and .qml would be a Shapefile's, which an export without
    // overwrite never replaces.
    SCOPED_TRACE(c.format);
    const std::string out = *dir + "/" + c.file;
    const auto report = export_json("--result " + shell_quote(tenerife()) + " --format " + c.format + " -o " + shell_quote(out));
    ASSERT_EQ(report["output"]["layers"][0]["features"], words);
    opened back(out);
    ASSERT_NE(back.ds, nullptr);
    OGRLayer* layer = back.ds->GetLayer(0);
    EXPECT_EQ(layer->GetFeatureCount(), words);
    ASSERT_NE(layer->GetSpatialRef(), nullptr);
    EXPECT_TRUE(layer->GetSpatialRef()->IsSame(dictionary->GetSpatialRef())) << "the CRS is kept";
    bool found = false;
    for (auto& f : *layer) {
      if (f->GetFieldAsInteger64("word_id") != 3) continue;
      found = true;
      EXPECT_EQ(f->GetFieldAsInteger64(c.members_field), members);
      EXPECT_NEAR(f->GetFieldAsDouble("area_m2"), area, 1e-6 * area);
      ASSERT_NE(f->GetGeometryRef(), nullptr);
      // OGR_G_Area, not toMultiPolygon(): a format may read a one-part MultiPolygon back as a Polygon.
      EXPECT_NEAR(OGR_G_Area(OGRGeometry::ToHandle(f->GetGeometryRef())), OGR_G_Area(OGRGeometry::ToHandle(third->GetGeometryRef())), 1e-3);
    }
    EXPECT_TRUE(found);
  }
  // The Shapefile's renamed fields are in the report, each at most 10 characters.
  const auto shp = export_json("--result " + shell_quote(tenerife()) + " --format shapefile --layers all -o " + shell_quote(*dir + "/shp_all"));
  EXPECT_EQ(shp["export"]["shapefile_fields"]["instances"]["building_error_m"], "bldg_err_m");
  for (const auto& [layer, fields] : shp["export"]["shapefile_fields"].items())
    for (const auto& [from, to] : fields.items()) EXPECT_LE(to.get<std::string>().size(), 10u) << layer << "." << from;
  EXPECT_EQ(count(*dir + "/shp_all/instance_buildings.shp", nullptr), result.ds->GetLayerByName("instance_buildings")->GetFeatureCount());
  EXPECT_EQ(count(*dir + "/shp_all/steps.dbf", nullptr), result.ds->GetLayerByName("steps")->GetFeatureCount());
  // The default QGIS style of each spatial layer goes beside its file (and into a GeoPackage's layer_styles).
  EXPECT_TRUE(fs::exists(*dir + "/d_geojson.qml"));
  EXPECT_TRUE(fs::exists(*dir + "/shp_all/instances.qml"));
  EXPECT_FALSE(fs::exists(*dir + "/shp_all/steps.qml"));
  EXPECT_EQ(count(*dir + "/d.gpkg", "layer_styles"), 1);
  // Every layer the build wrote, in one GeoPackage or one file each.
  const auto all = export_json("--result " + shell_quote(tenerife()) + " --format gpkg --layers all -o " + shell_quote(*dir + "/all.gpkg"));
  std::ifstream algorithms_file(std::string(URBANDICT_SCHEMAS) + "/algorithms.json");
  const auto algorithms = nlohmann::json::parse(algorithms_file);
  std::size_t build_layers = 0;
  for (const auto& a : algorithms["algorithms"])
    if (a["id"] == "build") build_layers = a["outputs"].size();
  EXPECT_EQ(all["output"]["layers"].size(), build_layers);
  const auto csv = export_json("--result " + shell_quote(tenerife()) + " --format csv --layers all -o " + shell_quote(*dir + "/csv_all"));
  EXPECT_EQ(count(*dir + "/csv_all/instances.csv", nullptr), result.ds->GetLayerByName("instances")->GetFeatureCount());
  EXPECT_TRUE(fs::exists(*dir + "/csv_all/instances.prj"));
  const auto geojson = export_json("--result " + shell_quote(tenerife()) + " --format geojson --layers all -o " + shell_quote(*dir + "/geojson_all"));
  EXPECT_EQ(count(*dir + "/geojson_all/clusters.geojson", nullptr), result.ds->GetLayerByName("clusters")->GetFeatureCount());
}

TEST_F(Export, CityJsonAndGlbPlaceEveryBuildingOnItsInstanceBuildings) {
  const auto node_path = run_command(shell_quote(tools("npm_tools.sh")));
  ASSERT_EQ(node_path.exit_code, 0) << node_path.err;
  const std::string modules = node_path.out.substr(0, node_path.out.find('\n'));
  struct city {
    std::string result;
    std::string extra;
    const char* crs;
    bool from_result;
  };
  // Tenerife is in UTM 28N (kept); Bubeneč in Web Mercator (1.56 x ground metres): UTM 33N;
  // Alexandria in degrees: UTM 18N (each building its own structure).
  for (const auto& c : {city{tenerife(), "", "EPSG:32628", true}, city{bubenec(), " --default-height 9", "EPSG:32633", false},
                        city{alexandria(), "", "EPSG:32618", false}}) {
    SCOPED_TRACE(c.result);
    const std::string cj = c.result + ".city.json", glb = c.result + ".glb";
    const auto a = export_json("--result " + shell_quote(c.result) + " --format cityjson -o " + shell_quote(cj) + c.extra);
    const auto b = export_json("--result " + shell_quote(c.result) + " --format glb -o " + shell_quote(glb) + c.extra);
    ASSERT_TRUE(a.contains("export") && b.contains("export"));
    EXPECT_EQ(a["export"]["crs"]["authority"], c.crs);
    EXPECT_EQ(a["export"]["crs"]["from_result"], c.from_result);
    EXPECT_EQ(a["export"]["structures"], b["export"]["structures"]);
    const auto& s = a["export"]["structures"];
    EXPECT_EQ(s["exported"].get<int>() + s["skipped_no_buildings"].get<int>() + s["skipped_no_height"].get<int>(), s["in_result"].get<int>());
    EXPECT_GT(s["exported"].get<int>(), 80);
    const auto check = run_command("/usr/bin/python3 " + shell_quote(tools("check_export.py")) + " " + shell_quote(c.result) + " --cityjson " +
                                   shell_quote(cj) + " --glb " + shell_quote(glb) + " --node-path " + shell_quote(modules) +
                                   " --tolerance 0.01 --min-mirrored 10");
    ASSERT_EQ(check.exit_code, 0) << check.err << check.out;
    const auto summary = nlohmann::json::parse(check.out);
    EXPECT_EQ(summary["cityjson"]["instances"], s["exported"]);
    EXPECT_EQ(summary["glb"]["instances"], s["exported"]);
    EXPECT_EQ(summary["glb"]["validator_errors"], 0);
    EXPECT_EQ(summary["glb"]["extensions_used"], nlohmann::json::array({"EXT_mesh_gpu_instancing"}));
    EXPECT_EQ(summary["glb"]["instanced"], s["exported"]);
    EXPECT_EQ(b["export"]["instancing"], "gpu");
    // Without instancing, for viewers that lack the extension: every structure its own node
    // and mesh, placed as exactly, and no extension declared.
    const std::string baked = c.result + ".baked.glb";
    const auto n = export_json("--result " + shell_quote(c.result) + " --format glb --instancing none -o " + shell_quote(baked) + c.extra);
    ASSERT_TRUE(n.contains("export"));
    EXPECT_EQ(n["export"]["instancing"], "none");
    EXPECT_EQ(n["export"]["structures"], b["export"]["structures"]);
    const auto baked_check = run_command("/usr/bin/python3 " + shell_quote(tools("check_export.py")) + " " + shell_quote(c.result) + " --glb " +
                                         shell_quote(baked) + " --node-path " + shell_quote(modules) + " --tolerance 0.01 --min-mirrored 10");
    ASSERT_EQ(baked_check.exit_code, 0) << baked_check.err << baked_check.out;
    const auto none = nlohmann::json::parse(baked_check.out)["glb"];
    EXPECT_EQ(none["validator_errors"], 0);
    EXPECT_EQ(none["validator_warnings"], 0);
    EXPECT_EQ(none["extensions_used"], nlohmann::json::array());
    EXPECT_EQ(none["instances"], s["exported"]);
    EXPECT_EQ(none["meshes"], s["exported"]);
    EXPECT_EQ(none["mesh_nodes"], s["exported"]);
    EXPECT_EQ(none["instanced"], 0);
    EXPECT_EQ(none["roof_triangles_up"], summary["glb"]["roof_triangles_up"]);
  }
  // Without a default height, Bubeneč (no height field) has nothing to draw: refused, saying why.
  for (const char* format : {"cityjson", "glb"}) {
    const std::string out = *dir + "/nothing." + (std::string(format) == "glb" ? "glb" : "json");
    const auto none = run_command(cli("export -q --result " + shell_quote(bubenec()) + " --format " + format + " -o " + shell_quote(out)));
    EXPECT_EQ(none.exit_code, 1);
    EXPECT_NE(none.err.find("nothing to draw in 3D"), std::string::npos) << none.err;
    EXPECT_NE(none.err.find("--default-height"), std::string::npos) << none.err;
    EXPECT_FALSE(fs::exists(out));
  }
}

// With --raster, each word's roofs carry its orthophoto patch: one PNG (the word atlas), UVs per
// word inside the window export --format atlas gives it, instancing as without; checked by the
// Khronos glTF-Validator and three.js, and the report by its schema.
TEST_F(Export, TexturedGlbMapsEachRoofIntoItsAtlasPatch) {
  const auto node_path = run_command(shell_quote(tools("npm_tools.sh")));
  ASSERT_EQ(node_path.exit_code, 0) << node_path.err;
  const std::string modules = node_path.out.substr(0, node_path.out.find('\n'));
  const std::string result = *dir + "/atlanta.gpkg", tif = shell_quote(sample_data("atlanta.tif"));
  const auto built = run_command(cli("build -q --buildings " + shell_quote(sample_data("atlanta.gpkg")) + " --eps 4 -o " + shell_quote(result)));
  ASSERT_EQ(built.exit_code, 0) << built.err;
  const std::string csv = *dir + "/atlanta-atlas.csv";
  export_json("--result " + shell_quote(result) + " --format atlas --raster " + tif + " -o " + shell_quote(*dir + "/atlanta-atlas.tif"));
  std::map<std::int64_t, std::array<double, 4>> windows;  // word id -> column, row, width, height
  std::ifstream table(csv);
  std::string line;
  std::getline(table, line);
  while (std::getline(table, line)) {
    std::array<double, 5> v{};
    std::stringstream fields(line);
    for (auto& x : v) {
      std::string field;
      std::getline(fields, field, ',');
      x = std::stod(field);
    }
    windows[static_cast<std::int64_t>(v[0])] = {v[1], v[2], v[3], v[4]};
  }
  ASSERT_FALSE(windows.empty());
  for (const char* instancing : {"gpu", "none"}) {
    SCOPED_TRACE(instancing);
    const std::string glb = *dir + "/atlanta-" + instancing + ".glb", report = glb + ".json";
    const auto r = run_command(cli("export -q --json --result " + shell_quote(result) + " --format glb --raster " + tif + " --default-height 6 --instancing " +
                                   instancing + " -o " + shell_quote(glb)));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::ofstream(report) << r.out;
    const auto e = nlohmann::json::parse(r.out)["export"];
    EXPECT_EQ(e["texture"]["words"], e["words"]["exported"]);
    EXPECT_LT(e["texture"]["max_fit_residual_m"].get<double>(), 0.01);
    const auto v = run_command("/usr/bin/python3 -c \"import json,sys,jsonschema; jsonschema.validate(json.load(open(sys.argv[1])), json.load(open(sys.argv[2])))\" " +
                               shell_quote(report) + " " + shell_quote(std::string(URBANDICT_SCHEMAS) + "/report.schema.json"));
    EXPECT_EQ(v.exit_code, 0) << v.err;
    const auto check = run_command("NODE_PATH=" + shell_quote(modules) + " node " + shell_quote(tools("check_glb.mjs")) + " " + shell_quote(glb));
    ASSERT_EQ(check.exit_code, 0) << check.err;
    const auto read = nlohmann::json::parse(check.out);
    EXPECT_EQ(read["errors"], 0) << read["messages"];
    EXPECT_EQ(read["warnings"], 0) << read["messages"];
    EXPECT_EQ(read["instances"].size(), e["structures"]["exported"]);
    EXPECT_EQ(read["roofsDown"], 0);
    const auto& t = read["texture"];
    EXPECT_EQ(t["images"], 1);
    EXPECT_EQ(t["textures"], 1);
    EXPECT_EQ(t["imageMimeTypes"], nlohmann::json::array({"image/png"}));
    EXPECT_GT(t["texturedPrimitives"].get<int>(), 0);
    EXPECT_EQ(t["withTexcoord"], t["texturedPrimitives"]);
    EXPECT_GE(t["uvMin"].get<double>(), 0.0);
    EXPECT_LE(t["uvMax"].get<double>(), 1.0);
    const double width = e["texture"]["width"].get<double>(), height = e["texture"]["height"].get<double>();
    EXPECT_EQ(t["uvBoxes"].size(), windows.size());
    for (const auto& [word, box] : t["uvBoxes"].items()) {
      SCOPED_TRACE("word " + word);
      ASSERT_TRUE(windows.count(std::stoll(word)));
      const auto& w = windows.at(std::stoll(word));
      EXPECT_GE(box[0].get<double>() * width, w[0] - 1e-3);
      EXPECT_GE(box[1].get<double>() * height, w[1] - 1e-3);
      EXPECT_LE(box[2].get<double>() * width, w[0] + w[2] + 1e-3);
      EXPECT_LE(box[3].get<double>() * height, w[1] + w[3] + 1e-3);
    }
  }
  // Without the raster, no image: the file as before textures.
  const std::string plain = *dir + "/atlanta-plain.glb";
  export_json("--result " + shell_quote(result) + " --format glb --default-height 6 -o " + shell_quote(plain));
  const auto check = run_command("NODE_PATH=" + shell_quote(modules) + " node " + shell_quote(tools("check_glb.mjs")) + " " + shell_quote(plain));
  ASSERT_EQ(check.exit_code, 0) << check.err;
  EXPECT_EQ(nlohmann::json::parse(check.out)["texture"]["images"], 0);
}

TEST_F(Export, ConvergenceIsAccountedForInTheGrid) {
  // Tenerife lies 1.4 degrees of longitude from UTM 28N's central meridian: a mirrored word's
  // rotation in the grid differs from its local rotation by twice the convergence there.
  const auto r = export_json("--result " + shell_quote(tenerife()) + " --format glb -o " + shell_quote(*dir + "/convergence.glb"));
  EXPECT_GT(r["export"]["placement"]["max_grid_rotation_difference_deg"].get<double>(), 1.0);
  EXPECT_LT(r["export"]["placement"]["max_residual_m"].get<double>(), 0.005);
}

TEST_F(Export, OutputsAreWholeOrAbsentAndTheSameEachTime) {
  const std::string r = shell_quote(tenerife());
  for (const auto& [format, file] : std::vector<std::pair<std::string, std::string>>{{"gpkg", "same.gpkg"}, {"cityjson", "same.city.json"}, {"glb", "same.glb"}, {"shapefile", "same.shp"}}) {
    const std::string out = *dir + "/" + file;
    export_json("--result " + r + " --format " + format + " -o " + shell_quote(out));
    const std::string first = digest(out);
    export_json("--result " + r + " --format " + format + " --overwrite -o " + shell_quote(out));
    EXPECT_EQ(digest(out), first) << format;
    // No overwrite: refused, the file untouched.
    const auto again = run_command(cli("export -q --result " + r + " --format " + format + " -o " + shell_quote(out)));
    EXPECT_NE(again.exit_code, 0);
    EXPECT_NE(again.err.find("exists"), std::string::npos) << again.err;
    EXPECT_EQ(digest(out), first);
  }
  // A wrong extension, the result itself, a missing directory: refused before anything is written.
  const auto wrong = run_command(cli("export -q --result " + r + " --format glb -o " + shell_quote(*dir + "/city.gltf")));
  EXPECT_NE(wrong.exit_code, 0);
  EXPECT_NE(wrong.err.find(".glb"), std::string::npos) << wrong.err;
  const auto self = run_command(cli("export -q --result " + r + " --format gpkg --overwrite -o " + r));
  EXPECT_NE(self.exit_code, 0);
  EXPECT_NE(self.err.find("one of the inputs"), std::string::npos) << self.err;
  const auto nowhere = run_command(cli("export -q --result " + r + " --format csv -o " + shell_quote(*dir + "/no/such/dir.csv")));
  EXPECT_NE(nowhere.exit_code, 0);
  const auto not_result = run_command(cli("export -q --result " + shell_quote(sample_data("tenerife.gpkg")) + " --format glb -o " + shell_quote(*dir + "/x.glb")));
  EXPECT_NE(not_result.exit_code, 0);
  EXPECT_NE(not_result.err.find("dictionary"), std::string::npos) << not_result.err;
  EXPECT_FALSE(fs::exists(*dir + "/x.glb"));
  // Nothing half-written is left beside the outputs.
  for (const auto& entry : fs::directory_iterator(*dir))
    EXPECT_EQ(entry.path().filename().string().find(".partial-"), std::string::npos) << entry.path();
}

TEST_F(Export, ReportMatchesItsSchema) {
  const std::string report = *dir + "/export_report.json";
  const auto r = run_command(cli("export -q --json --result " + shell_quote(tenerife()) + " --format cityjson -o " + shell_quote(*dir + "/schema.city.json")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ofstream(report) << r.out;
  const auto v = run_command("/usr/bin/python3 -c \"import json,sys,jsonschema; jsonschema.validate(json.load(open(sys.argv[1])), json.load(open(sys.argv[2])))\" " +
                             shell_quote(report) + " " + shell_quote(std::string(URBANDICT_SCHEMAS) + "/report.schema.json"));
  EXPECT_EQ(v.exit_code, 0) << v.err;
}

}  // namespace
