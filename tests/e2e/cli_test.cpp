// The urbandict command line as an analyst meets it, on the real sample data: summaries, real
// GeoPackages out, exit codes, clear errors, untouched inputs, deterministic output.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <ogrsf_frmts.h>

#include "support/cli.hpp"
#include "support/test_support.hpp"

namespace {

namespace fs = std::filesystem;
using urbandict::test::cli;
using urbandict::test::run_command;
using urbandict::test::sample_data;
using urbandict::test::shell_quote;
using urbandict::test::test_data;

std::string bubenec_inputs() {
  const std::string g = shell_quote(sample_data("bubenec.gpkg"));
  return "--parcels " + g + " --parcels-layer plots --buildings " + g + " --buildings-layer buildings";
}

// Every feature of a layer as text, in order: its fields and its geometry.
std::vector<std::string> layer_dump(const std::string& path, const char* name) {
  std::vector<std::string> rows;
  GDALDatasetUniquePtr ds(GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY));
  if (!ds) return {"cannot open " + path};
  OGRLayer* layer = ds->GetLayerByName(name);
  if (layer == nullptr) return {"no layer " + std::string(name)};
  for (const auto& f : *layer) {
    std::string row = std::to_string(f->GetFID());
    for (int i = 0; i < f->GetFieldCount(); ++i) row += "|" + std::string(f->GetFieldAsString(i));
    if (const OGRGeometry* g = f->GetGeometryRef()) {
      char* wkt = nullptr;
      g->exportToWkt(&wkt, wkbVariantIso);
      row += "|" + std::string(wkt);
      CPLFree(wkt);
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

// The value of one row of a result's run table, or "(none)".
std::string run_row(const std::string& result, const std::string& key) {
  GDALDatasetUniquePtr ds(GDALDataset::Open(result.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY));
  OGRLayer* run = ds ? ds->GetLayerByName("run") : nullptr;
  if (run == nullptr) return "cannot open the run table of " + result;
  for (const auto& f : *run)
    if (f->GetFieldAsString("key") == key) return f->GetFieldAsString("value");
  return "(none)";
}

class Cli : public ::testing::Test {
protected:
  void SetUp() override {
    dir = urbandict::test::scratch_dir("cli");
    inputs_before = urbandict::test::digest_tree(URBANDICT_SAMPLE_DATA);
    data_before = urbandict::test::digest_tree(URBANDICT_TEST_DATA);
  }
  void TearDown() override {
    EXPECT_EQ(inputs_before, urbandict::test::digest_tree(URBANDICT_SAMPLE_DATA)) << "sample_gpkg changed";
    EXPECT_EQ(data_before, urbandict::test::digest_tree(URBANDICT_TEST_DATA)) << "tests/data changed";
    fs::remove_all(dir);
  }
  std::string dir;
  std::vector<std::pair<std::string, std::string>> inputs_before, data_before;
};

TEST_F(Cli, InspectPrintsASummary) {
  const auto r = run_command(cli("inspect " + bubenec_inputs() + " --quiet"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("EPSG:3857"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("407 features: 406 accepted"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("below_min_area 1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("structures 406"), std::string::npos) << r.out;
}

TEST_F(Cli, InspectRasterInAnotherCrs) {
  const auto r = run_command(cli("inspect --buildings " + shell_quote(sample_data("alexandria.gpkg")) +
                                 " --height-field HEIGHT --raster " + shell_quote(sample_data("alexandria_hag.tif")) + " --json -q"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto report = nlohmann::json::parse(r.out);
  const auto& raster = report["inputs"]["raster"];
  EXPECT_EQ(raster["crs"]["authority"], "EPSG:26918");
  EXPECT_EQ(report["inputs"]["buildings"]["crs"]["authority"], "EPSG:4326");
  EXPECT_EQ(raster["coverage"]["structures"], 84);
  EXPECT_GE(raster["coverage"]["covered"].get<int>(), 80);
  EXPECT_EQ(raster["overviews"].size(), 2u);
  // Atlanta's image does not overlap Alexandria: nothing covered.
  const auto away = run_command(cli("inspect --buildings " + shell_quote(sample_data("alexandria.gpkg")) + " --raster " +
                                    shell_quote(sample_data("atlanta.tif")) + " --json -q"));
  ASSERT_EQ(away.exit_code, 0) << away.err;
  const auto away_report = nlohmann::json::parse(away.out);
  EXPECT_EQ(away_report["inputs"]["raster"]["coverage"]["covered"], 0);
  EXPECT_NE(away_report["warnings"].dump().find("the raster covers none of the structures"), std::string::npos) << away_report["warnings"];
}

TEST_F(Cli, BuildWritesRealLayersInGroundMetres) {
  const std::string out = dir + "/bubenec.gpkg";
  const auto r = run_command(cli("build " + bubenec_inputs() + " --eps 1 -o " + shell_quote(out) + " -q"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("output"), std::string::npos);
  GDALAllRegister();
  GDALDataset* ds = GDALDataset::Open(out.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY);
  ASSERT_NE(ds, nullptr);
  OGRLayer* structures = ds->GetLayerByName("structures");
  OGRLayer* rejected = ds->GetLayerByName("rejected");
  OGRLayer* run = ds->GetLayerByName("run");
  ASSERT_TRUE(structures && rejected && run);
  EXPECT_EQ(structures->GetFeatureCount(), 406);
  EXPECT_EQ(rejected->GetFeatureCount(), 1);
  EXPECT_EQ(run->GetGeomType(), wkbNone);
  EXPECT_STREQ(structures->GetSpatialRef()->GetAuthorityCode(nullptr), "3857");
  // Fields as declared in schemas/v1/layers.json, in that order.
  std::ifstream schema_file(std::string(URBANDICT_SCHEMAS) + "/layers.json");
  const auto schema = nlohmann::json::parse(schema_file);
  const auto& fields = schema["layers"]["structures"]["fields"];
  ASSERT_EQ(structures->GetLayerDefn()->GetFieldCount(), static_cast<int>(fields.size()));
  for (std::size_t i = 0; i < fields.size(); ++i)
    EXPECT_EQ(structures->GetLayerDefn()->GetFieldDefn(static_cast<int>(i))->GetNameRef(), fields[i]["name"].get<std::string>());
  double ground = 0, projected = 0;
  for (auto& f : *structures) {
    ground += f->GetFieldAsDouble("area_m2");
    projected += f->GetGeometryRef()->toMultiPolygon()->get_Area();
  }
  EXPECT_NEAR(projected / ground, 2.43, 0.02) << "area_m2 must be ground m2, not Web-Mercator m2";
  bool has_request = false, has_fingerprint = false;
  for (auto& f : *run) {
    const std::string key = f->GetFieldAsString("key");
    has_request = has_request || key == "request";
    has_fingerprint = has_fingerprint || (key == "input.parcels.files" && std::string(f->GetFieldAsString("value")).find("sha256") != std::string::npos);
  }
  EXPECT_TRUE(has_request);
  EXPECT_TRUE(has_fingerprint);
  GDALClose(ds);
}

// The dictionary through the command line on two real layers: every layer of layers.json
// readable by ogrinfo and by GDAL's Python, in the input's CRS, one instance per structure, the
// related tables followed by GDAL.
TEST_F(Cli, BuildWritesTheDictionaryLayersReadableByGdal) {
  struct case_t {
    std::string args, epsg;
    int structures;
  };
  const std::string t = shell_quote(sample_data("tenerife.gpkg"));
  const std::vector<case_t> cases = {
      {bubenec_inputs(), "3857", 406},
      {"--parcels " + t + " --parcels-layer parcels --buildings " + t + " --buildings-layer buildings --floors-field floors", "32628", 186}};
  std::ifstream schema_file(std::string(URBANDICT_SCHEMAS) + "/layers.json");
  const auto schema = nlohmann::json::parse(schema_file);
  // The layers build declares (other algorithms write other layers of layers.json).
  std::ifstream algorithms_file(std::string(URBANDICT_SCHEMAS) + "/algorithms.json");
  const auto algorithms = nlohmann::json::parse(algorithms_file);
  std::set<std::string> outputs;
  for (const auto& a : algorithms["algorithms"])
    if (a["id"] == "build") outputs = a["outputs"].get<std::set<std::string>>();
  ASSERT_FALSE(outputs.empty());
  for (const auto& c : cases) {
    const std::string out = dir + "/dictionary.gpkg";
    const auto r = run_command(cli("build " + c.args + " --eps 1 -o " + shell_quote(out) + " --overwrite -q"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("words for"), std::string::npos) << r.out;
    for (const auto& [name, layer] : schema["layers"].items()) {
      if (!outputs.count(name)) continue;
      const auto info = run_command("ogrinfo -ro -so " + shell_quote(out) + " " + name);
      EXPECT_EQ(info.exit_code, 0) << name << ": " << info.err;
      if (layer["geometry"] != "None") {
        EXPECT_NE(info.out.find("ID[\"EPSG\"," + c.epsg + "]]"), std::string::npos) << name << " not in EPSG:" << c.epsg;
      }
    }
    // GDAL's Python: one instance per structure, every word used, both relations.
    const std::string check = "/usr/bin/python3 -c \"import sys; from osgeo import gdal; gdal.UseExceptions(); "
                              "ds = gdal.OpenEx(sys.argv[1], gdal.OF_VECTOR); i = ds.GetLayerByName('instances'); d = ds.GetLayerByName('dictionary'); "
                              "words = set(f['word_id'] for f in i); "
                              "print(i.GetFeatureCount(), d.GetFeatureCount() == len(words), sorted(ds.GetRelationshipNames()))\" " + shell_quote(out);
    const auto py = run_command(check);
    ASSERT_EQ(py.exit_code, 0) << py.err;
    EXPECT_EQ(py.out, std::to_string(c.structures) + " True ['dictionary_clusters_features', 'instances_dictionary_features']\n");
  }
}

// Inputs by GDAL virtual paths, as any GDAL user passes them: a GeoPackage inside a zip and a
// gzipped GeoJSON are read, fingerprinted through GDAL's virtual file system, and nothing is
// written beside them (GDAL's /vsigzip/ would keep a ".properties" index beside the .gz).
TEST_F(Cli, GdalVirtualPathsAreReadAndNothingIsWrittenBesideThem) {
  const std::string gpkg = dir + "/tenerife.gpkg", zip = dir + "/tenerife.zip", geojson = dir + "/tenerife.geojson";
  fs::copy_file(sample_data("tenerife.gpkg"), gpkg);
  ASSERT_EQ(run_command("cd " + shell_quote(dir) + " && /usr/bin/python3 -m zipfile -c tenerife.zip tenerife.gpkg").exit_code, 0);
  ASSERT_EQ(run_command("ogr2ogr -f GeoJSON " + shell_quote(geojson) + " " + shell_quote(gpkg) + " parcels && gzip -f " + shell_quote(geojson)).exit_code, 0);
  fs::remove(gpkg);
  const std::string zip_digest = urbandict::test::digest(zip), gz_digest = urbandict::test::digest(geojson + ".gz");
  const std::string out = dir + "/out";
  fs::create_directory(out);
  const auto zipped = run_command(cli("build --parcels " + shell_quote("/vsizip/" + zip + "/tenerife.gpkg") + " --parcels-layer parcels --eps 1 -q --json -o " +
                                      shell_quote(out + "/zip.gpkg")));
  ASSERT_EQ(zipped.exit_code, 0) << zipped.err;
  const auto gzipped = run_command(cli("build --parcels " + shell_quote("/vsigzip/" + geojson + ".gz") + " --eps 1 -q --json -o " + shell_quote(out + "/gz.gpkg")));
  ASSERT_EQ(gzipped.exit_code, 0) << gzipped.err;
  // The same parcels either way, and each input's bytes fingerprinted as GDAL read them.
  const auto a = nlohmann::json::parse(zipped.out), b = nlohmann::json::parse(gzipped.out);
  EXPECT_EQ(a["dictionary"]["structures"], 186);
  EXPECT_EQ(b["dictionary"]["structures"], 186);
  EXPECT_EQ(a["inputs"]["parcels"]["files"][0]["bytes"].get<std::uintmax_t>(), fs::file_size(sample_data("tenerife.gpkg")));
  EXPECT_EQ(a["inputs"]["parcels"]["files"][0]["sha256"], urbandict::test::digest(sample_data("tenerife.gpkg")));
  // A virtual path has no form relative to the result: it is recorded as given, and a cut
  // reads it so.
  EXPECT_EQ(run_row(out + "/zip.gpkg", "input.parcels.absolute"), "/vsizip/" + zip + "/tenerife.gpkg");
  EXPECT_EQ(run_row(out + "/zip.gpkg", "input.parcels.relative"), "(none)");
  const auto cut = run_command(cli("cut --result " + shell_quote(out + "/zip.gpkg") + " --eps 0.5 -q --json -o " + shell_quote(out + "/zip-cut.gpkg")));
  ASSERT_EQ(cut.exit_code, 0) << cut.err;
  EXPECT_EQ(nlohmann::json::parse(cut.out)["cut"]["inputs"]["parcels"], nlohmann::json({{"path", "/vsizip/" + zip + "/tenerife.gpkg"}, {"found", "absolute"}}));
  // Nothing beside the inputs, and the inputs as they were.
  std::vector<std::string> beside;
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.is_regular_file()) beside.push_back(entry.path().filename().string());
  std::sort(beside.begin(), beside.end());
  EXPECT_EQ(beside, (std::vector<std::string>{"tenerife.geojson.gz", "tenerife.zip"}));
  EXPECT_EQ(urbandict::test::digest(zip), zip_digest);
  EXPECT_EQ(urbandict::test::digest(geojson + ".gz"), gz_digest);
}

// The other virtual file systems a GDAL user names: a GeoPackage inside a tar, and one served
// over HTTP (/vsicurl/, as /vsis3/ reads too) by a server on 127.0.0.1 that answers byte
// ranges as real servers do. Each is read, fingerprinted by its bytes, and gives the build.
TEST_F(Cli, TarAndHttpInputsAreReadThroughGdal) {
  const std::string served = dir + "/served", gpkg = served + "/tenerife.gpkg", tar = dir + "/tenerife.tar";
  fs::create_directory(served);
  fs::copy_file(sample_data("tenerife.gpkg"), gpkg);
  ASSERT_EQ(run_command("tar -C " + shell_quote(served) + " -cf " + shell_quote(tar) + " tenerife.gpkg").exit_code, 0);
  const std::string port_file = dir + "/port";
  // The server outlives no test: it is stopped at the end, and by timeout if the test dies.
  ASSERT_EQ(run_command("timeout 300 /usr/bin/python3 " + shell_quote(std::string(URBANDICT_SOURCE_DIR) + "/tests/support/range_http_server.py") + " " +
                        shell_quote(served) + " " + shell_quote(port_file) + " > /dev/null 2>&1 &")
                .exit_code, 0);
  for (int i = 0; i < 100 && !fs::exists(port_file); ++i) run_command("sleep 0.1");
  ASSERT_TRUE(fs::exists(port_file)) << "the HTTP server did not start";
  std::string port, pid;
  std::ifstream(port_file) >> port >> pid;
  const std::string url = "/vsicurl/http://127.0.0.1:" + port + "/tenerife.gpkg";
  const auto from_tar = run_command(cli("build --parcels " + shell_quote("/vsitar/" + tar + "/tenerife.gpkg") + " --parcels-layer parcels --eps 1 -q --json -o " +
                                        shell_quote(dir + "/tar.gpkg")));
  const auto from_http = run_command(cli("build --parcels " + shell_quote(url) + " --parcels-layer parcels --eps 1 -q --json -o " + shell_quote(dir + "/http.gpkg")));
  run_command("kill " + pid + " 2> /dev/null");
  ASSERT_EQ(from_tar.exit_code, 0) << from_tar.err;
  ASSERT_EQ(from_http.exit_code, 0) << from_http.err;
  for (const auto& r : {nlohmann::json::parse(from_tar.out), nlohmann::json::parse(from_http.out)}) {
    EXPECT_EQ(r["dictionary"]["structures"], 186);
    EXPECT_EQ(r["inputs"]["parcels"]["files"][0]["sha256"], urbandict::test::digest(sample_data("tenerife.gpkg")));
  }
  EXPECT_EQ(nlohmann::json::parse(from_http.out)["inputs"]["parcels"]["files"][0]["path"], url);
  // The same words either way: the bytes are the same.
  EXPECT_EQ(layer_dump(dir + "/tar.gpkg", "instances"), layer_dump(dir + "/http.gpkg", "instances"));
}

// A GeoPackage whose layer has the undefined SRS of the standard (srs_id 0, what ogr2ogr writes
// for a source with no CRS, or -1) declares no CRS: the run says so, and --assume-crs applies.
// (Taken as a CRS, srs_id 0 is geographic, and every UTM coordinate was transform_failed.)
TEST_F(Cli, UndefinedGeoPackageSrsIsNoCrsAndAssumeCrsApplies) {
  const std::string geojson = dir + "/plain.geojson", zero = dir + "/srs0.gpkg", minus = dir + "/srs-1.gpkg";
  ASSERT_EQ(run_command("ogr2ogr -f GeoJSON -lco RFC7946=NO " + shell_quote(geojson) + " " + shell_quote(sample_data("tenerife.gpkg")) +
                        " parcels && /usr/bin/python3 -c \"import json,sys; d=json.load(open(sys.argv[1])); d.pop('crs', None); "
                        "json.dump(d, open(sys.argv[1], 'w'))\" " + shell_quote(geojson) + " && ogr2ogr -f GPKG -a_srs None " + shell_quote(zero) +
                        " " + shell_quote(geojson) + " -nln parcels")
                .exit_code, 0);
  ASSERT_EQ(run_command("sqlite3 " + shell_quote(zero) + " 'SELECT srs_id FROM gpkg_geometry_columns'").out, "0\n");
  fs::copy_file(zero, minus);
  ASSERT_EQ(run_command("sqlite3 " + shell_quote(minus) + " 'UPDATE gpkg_geometry_columns SET srs_id = -1; UPDATE gpkg_contents SET srs_id = -1'").exit_code, 0);
  for (const std::string& input : {zero, minus}) {
    const auto refused = run_command(cli("build --parcels " + shell_quote(input) + " --eps 1 -q -o " + shell_quote(dir + "/refused.gpkg")));
    EXPECT_NE(refused.exit_code, 0) << input;
    EXPECT_NE(refused.err.find("declares no CRS"), std::string::npos) << refused.err;
    const auto assumed = run_command(cli("build --parcels " + shell_quote(input) + " --assume-crs EPSG:32628 --eps 1 -q --json --overwrite -o " +
                                         shell_quote(dir + "/assumed.gpkg")));
    ASSERT_EQ(assumed.exit_code, 0) << assumed.err;
    EXPECT_EQ(nlohmann::json::parse(assumed.out)["dictionary"]["structures"], 186) << input;
  }
}

// RFC 7946: GeoJSON names no CRS, its coordinates are WGS 84 longitude/latitude, and the
// TopoJSON files GDAL reads are so too. A file of either without a CRS is read so, and the
// report says the CRS was taken, not declared; one whose coordinates cannot be degrees is
// refused, naming the file.
TEST_F(Cli, GeoJsonAndTopoJsonWithoutCrsAreWgs84WithAWarning) {
  const std::string plain = dir + "/plots.geojson", named = dir + "/named.geojson", topo = dir + "/plots.topojson", utm = dir + "/utm.geojson";
  const std::string plots = shell_quote(sample_data("bubenec.gpkg")) + " plots -t_srs EPSG:4326 -limit 40";
  ASSERT_EQ(run_command("ogr2ogr -f GeoJSON -lco RFC7946=YES " + shell_quote(plain) + " " + plots).exit_code, 0);
  ASSERT_EQ(run_command("ogr2ogr -f GeoJSON -lco RFC7946=NO " + shell_quote(named) + " " + plots).exit_code, 0);
  ASSERT_EQ(run_command("/usr/bin/python3 " + shell_quote(std::string(URBANDICT_SOURCE_DIR) + "/tests/e2e/geojson_to_topojson.py") + " " +
                        shell_quote(plain) + " " + shell_quote(topo) + " plots").exit_code, 0);
  const auto text = [](const std::string& path) {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  ASSERT_EQ(text(plain).find("\"crs\""), std::string::npos) << "RFC7946=YES writes no crs member";
  ASSERT_NE(text(named).find("\"crs\""), std::string::npos);
  std::int64_t structures = -1;
  for (const auto& [input, driver] : std::vector<std::pair<std::string, std::string>>{{plain, "GeoJSON"}, {topo, "TopoJSON"}}) {
    SCOPED_TRACE(driver);
    const auto r = run_command(cli("build --parcels " + shell_quote(input) + " --eps 1 -q --json -o " + shell_quote(input + ".gpkg")));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto report = nlohmann::json::parse(r.out);
    EXPECT_EQ(report["inputs"]["parcels"]["driver"], driver);
    EXPECT_EQ(report["inputs"]["parcels"]["crs"]["authority"], "EPSG:4326");
    EXPECT_EQ(report["inputs"]["parcels"]["crs"]["assumed"], true);
    EXPECT_NE(report["warnings"].dump().find("parcels: '" + input + "' (" + driver + ") declares no CRS: its coordinates were taken as WGS 84"),
              std::string::npos) << report["warnings"];
    if (structures < 0) structures = report["dictionary"]["structures"];
    EXPECT_EQ(report["dictionary"]["structures"], structures) << "the same parcels either way";
    EXPECT_GT(structures, 30);
    // The summary says it too.
    const auto summary = run_command(cli("inspect --parcels " + shell_quote(input) + " -q"));
    EXPECT_NE(summary.out.find("assumed (the source declares none)"), std::string::npos) << summary.out;
  }
  // A GeoJSON that names its CRS: no warning, nothing assumed.
  const auto declared = run_command(cli("build --parcels " + shell_quote(named) + " --eps 1 -q --json -o " + shell_quote(named + ".gpkg")));
  ASSERT_EQ(declared.exit_code, 0) << declared.err;
  const auto declared_report = nlohmann::json::parse(declared.out);
  EXPECT_EQ(declared_report["inputs"]["parcels"]["crs"]["assumed"], false);
  EXPECT_EQ(declared_report["warnings"].dump().find("declares no CRS"), std::string::npos) << declared_report["warnings"];
  // UTM coordinates in a GeoJSON without a CRS are not degrees: refused, naming the file.
  ASSERT_EQ(run_command("ogr2ogr -f GeoJSON -lco RFC7946=NO " + shell_quote(utm) + " " + shell_quote(sample_data("tenerife.gpkg")) +
                        " parcels && /usr/bin/python3 -c \"import json,sys; d=json.load(open(sys.argv[1])); d.pop('crs'); "
                        "json.dump(d, open(sys.argv[1], 'w'))\" " + shell_quote(utm)).exit_code, 0);
  const auto refused = run_command(cli("build --parcels " + shell_quote(utm) + " --eps 1 -q -o " + shell_quote(utm + ".gpkg")));
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("parcels layer 'parcels' of '" + utm + "' declares no CRS, so it is WGS 84 longitude/latitude (RFC 7946)"), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("outside -180..180, -90..90"), std::string::npos) << refused.err;
  EXPECT_FALSE(fs::exists(utm + ".gpkg"));
}

TEST_F(Cli, SameInputSameBytes) {
  // Same parameters, output path included (it is recorded in the run table).
  const std::string a = dir + "/a.gpkg";
  ASSERT_EQ(run_command(cli("build " + bubenec_inputs() + " --eps 1 -q -o " + shell_quote(a))).exit_code, 0);
  const std::string first = urbandict::test::digest(a);
  fs::remove(a);
  ASSERT_EQ(run_command(cli("build " + bubenec_inputs() + " --eps 1 -q -o " + shell_quote(a))).exit_code, 0);
  EXPECT_EQ(urbandict::test::digest(a), first);
}

TEST_F(Cli, ThreadsChangeNoByte) {
  const std::string a = dir + "/a.gpkg";
  ASSERT_EQ(run_command(cli("build " + bubenec_inputs() + " --eps 1 -q --threads 1 -o " + shell_quote(a))).exit_code, 0);
  const std::string one = urbandict::test::digest(a);
  fs::remove(a);
  ASSERT_EQ(run_command(cli("build " + bubenec_inputs() + " --eps 1 -q --threads 2 -o " + shell_quote(a))).exit_code, 0);
  EXPECT_EQ(urbandict::test::digest(a), one);
  fs::remove(a);
  const auto r = run_command(cli("build " + bubenec_inputs() + " --eps 1 -q --threads -1 -o " + shell_quote(a)));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("--threads"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(a));
}

// build --eps 0.5,2: one reading of the inputs, one result per eps named by it, each the very
// layers a build at that eps alone writes, and a run table a cut reads as any build's.
TEST_F(Cli, SeveralEpsInOneBuildGiveTheResultsOfSeparateBuilds) {
  const std::string both = dir + "/city.gpkg";
  const auto r = run_command(cli("build " + bubenec_inputs() + " --eps 0.5,2 --json -q -o " + shell_quote(both)));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto report = nlohmann::json::parse(r.out);
  ASSERT_EQ(report["results"].size(), 2u);
  EXPECT_FALSE(report.contains("dictionary"));
  const std::string report_file = dir + "/report.json";
  std::ofstream(report_file) << r.out;
  const auto v = run_command("/usr/bin/python3 -c \"import json,sys,jsonschema; jsonschema.validate(json.load(open(sys.argv[1])), json.load(open(sys.argv[2])))\" " +
                             shell_quote(report_file) + " " + shell_quote(std::string(URBANDICT_SCHEMAS) + "/report.schema.json"));
  EXPECT_EQ(v.exit_code, 0) << v.err;
  for (const auto& [eps, name] : std::vector<std::pair<std::string, std::string>>{{"0.5", "city_eps0.5"}, {"2", "city_eps2"}}) {
    const std::string one = dir + "/alone" + eps + ".gpkg";
    ASSERT_TRUE(fs::exists(dir + "/" + name + ".gpkg")) << name;
    ASSERT_EQ(run_command(cli("build " + bubenec_inputs() + " --eps " + eps + " -q -o " + shell_quote(one))).exit_code, 0);
    for (const char* layer : {"structures", "dictionary", "instances", "instance_buildings", "clusters", "acquisition_sites", "class_tree", "steps", "rejected"})
      EXPECT_EQ(layer_dump(dir + "/" + name + ".gpkg", layer), layer_dump(one, layer)) << name << " " << layer;
  }
  EXPECT_NE(report["results"][0]["dictionary"]["words"], report["results"][1]["dictionary"]["words"]);
  const auto cut = run_command(cli("cut --result " + shell_quote(dir + "/city_eps2.gpkg") + " --eps 1 -q -o " + shell_quote(dir + "/cut.gpkg")));
  EXPECT_EQ(cut.exit_code, 0) << cut.err;

  // Refused before any work: a value twice, a list where one is taken, a target that exists.
  const auto twice = run_command(cli("build " + bubenec_inputs() + " --eps 1,1 -q -o " + shell_quote(dir + "/twice.gpkg")));
  EXPECT_EQ(twice.exit_code, 2);
  EXPECT_NE(twice.err.find("parameters.eps: 1.0 is given twice"), std::string::npos) << twice.err;
  const auto cut_list = run_command(cli("cut --result " + shell_quote(dir + "/city_eps2.gpkg") + " --eps 0.5,1 -q -o " + shell_quote(dir + "/c.gpkg")));
  EXPECT_EQ(cut_list.exit_code, 2);
  EXPECT_NE(cut_list.err.find("is not a number"), std::string::npos) << cut_list.err;
  const auto exists = run_command(cli("build " + bubenec_inputs() + " --eps 1,2 -q -o " + shell_quote(both)));
  EXPECT_EQ(exists.exit_code, 1);
  EXPECT_NE(exists.err.find("city_eps2.gpkg"), std::string::npos) << exists.err;
  EXPECT_FALSE(fs::exists(dir + "/city_eps1.gpkg")) << "a result was written although another could not be";

  // The HTML report too: one per result, named as its output.
  const auto html = run_command(cli("build " + bubenec_inputs() + " --eps 1,2 -q -o " + shell_quote(dir + "/h.gpkg") + " --html " + shell_quote(dir + "/h.html")));
  ASSERT_EQ(html.exit_code, 0) << html.err;
  for (const char* name : {"h_eps1.gpkg", "h_eps1.html", "h_eps2.gpkg", "h_eps2.html"}) EXPECT_TRUE(fs::exists(dir + "/" + name)) << name;
  EXPECT_NE(html.out.find("report     " + dir + "/h_eps2.html"), std::string::npos) << html.out;
}

// A build cut from its class tree through the command line, on a copy of the sample: the same
// layers as build, every instance within the cut's eps, a words target, and the refusals.
TEST_F(Cli, CutABuildAtASmallerEpsAndAtAWordsTarget) {
  const std::string input = dir + "/bubenec.gpkg", built = dir + "/eps2.gpkg", cut = dir + "/cut1.gpkg", target = dir + "/w250.gpkg";
  fs::copy_file(sample_data("bubenec.gpkg"), input);
  const std::string g = shell_quote(input);
  ASSERT_EQ(run_command(cli("build --parcels " + g + " --parcels-layer plots --buildings " + g + " --buildings-layer buildings --eps 2 -q -o " +
                            shell_quote(built))).exit_code, 0);
  const auto r = run_command(cli("cut --result " + shell_quote(built) + " --eps 1 -o " + shell_quote(cut) + " -q --json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto report = nlohmann::json::parse(r.out);
  EXPECT_EQ(report["cut"]["eps"], 1.0);
  std::ifstream schema_file(std::string(URBANDICT_SCHEMAS) + "/algorithms.json");
  const auto algorithms = nlohmann::json::parse(schema_file);
  for (const auto& a : algorithms["algorithms"]) {
    if (a["id"] != "cut") continue;
    for (const auto& layer : a["outputs"]) EXPECT_EQ(run_command("ogrinfo -ro -so " + shell_quote(cut) + " " + layer.get<std::string>()).exit_code, 0) << layer;
  }
  const auto max_error = run_command("ogrinfo -ro -q -sql 'SELECT MAX(error_m) AS e, COUNT(*) AS n FROM instances' " + shell_quote(cut));
  ASSERT_EQ(max_error.exit_code, 0) << max_error.err;
  EXPECT_NE(max_error.out.find("n (Integer) = 406"), std::string::npos) << max_error.out;
  const auto at = max_error.out.find("e (Real) = ");
  ASSERT_NE(at, std::string::npos) << max_error.out;
  EXPECT_LE(std::stod(max_error.out.substr(at + 11)), 1.0);

  const auto w = run_command(cli("cut --result " + shell_quote(built) + " --words 250 -o " + shell_quote(target) + " -q --json"));
  ASSERT_EQ(w.exit_code, 0) << w.err;
  const auto by_words = nlohmann::json::parse(w.out);
  EXPECT_LE(by_words["dictionary"]["words"].get<int>(), 250);
  // The level depends on the class tree the build made; the summary must name the one cut at.
  const double level = by_words["cut"]["eps"].get<double>();
  EXPECT_GT(level, 1.0);
  EXPECT_LT(level, 2.0);
  char expected[128];
  std::snprintf(expected, sizeof expected, "cut at eps %.4f (the smallest with at most 250 words) from its eps 2.0000", level);
  const auto summary = run_command(cli("cut --result " + shell_quote(built) + " --words 250 -o " + shell_quote(target) + " -q --overwrite"));
  ASSERT_EQ(summary.exit_code, 0) << summary.err;
  EXPECT_NE(summary.out.find(expected), std::string::npos) << summary.out;

  const auto both = run_command(cli("cut --result " + shell_quote(built) + " --words 250 --eps 1 -o " + shell_quote(dir + "/no.gpkg") + " -q"));
  EXPECT_EQ(both.exit_code, 2);
  EXPECT_NE(both.err.find("give only one of eps, words"), std::string::npos) << both.err;
  const auto above = run_command(cli("cut --result " + shell_quote(built) + " --eps 3 -o " + shell_quote(dir + "/no.gpkg") + " -q"));
  EXPECT_EQ(above.exit_code, 2);
  EXPECT_NE(above.err.find("is above the eps of"), std::string::npos) << above.err;
  EXPECT_FALSE(fs::exists(dir + "/no.gpkg"));
}

// A result records each input absolute and relative to itself; a cut reads the inputs again
// from the relative path first (the result moved with its inputs), then the absolute one (the
// result moved alone), and says which. A result without the two forms (an older one) is read
// from the paths as the build was given them.
TEST_F(Cli, CutFindsItsInputsAfterTheResultMoved) {
  const std::string project = dir + "/project", moved = dir + "/moved";
  fs::create_directories(project + "/data");
  fs::create_directories(project + "/out");
  fs::copy_file(sample_data("atlanta.gpkg"), project + "/data/atlanta.gpkg");
  fs::copy_file(sample_data("atlanta.tif"), project + "/data/atlanta.tif");
  // Given relative to the directory the build runs in, as a user in a project folder would.
  const auto built = run_command("cd " + shell_quote(project) + " && " +
                                 cli("build --buildings data/atlanta.gpkg --raster data/atlanta.tif --eps 2 -q -o out/city.gpkg"));
  ASSERT_EQ(built.exit_code, 0) << built.err;
  const std::string result = project + "/out/city.gpkg";
  EXPECT_EQ(run_row(result, "input.buildings.path"), "data/atlanta.gpkg");
  EXPECT_EQ(run_row(result, "input.buildings.relative"), "../data/atlanta.gpkg");
  EXPECT_EQ(run_row(result, "input.buildings.absolute"), fs::path(project + "/data/atlanta.gpkg").lexically_normal().string());
  EXPECT_EQ(run_row(result, "input.raster.relative"), "../data/atlanta.tif");
  EXPECT_EQ(run_row(result, "input.parcels.relative"), "(none)");

  // In place both forms hold: the relative one is tried first.
  const auto in_place = run_command(cli("cut --result " + shell_quote(result) + " --eps 1 -q --json -o " + shell_quote(project + "/out/in-place.gpkg")));
  ASSERT_EQ(in_place.exit_code, 0) << in_place.err;
  EXPECT_EQ(nlohmann::json::parse(in_place.out)["cut"]["inputs"]["buildings"],
            nlohmann::json({{"path", project + "/data/atlanta.gpkg"}, {"found", "relative"}}));

  // The result alone, elsewhere: its relative paths lead nowhere, the absolute ones still hold.
  fs::create_directories(dir + "/alone/deeper");
  fs::copy_file(result, dir + "/alone/deeper/city.gpkg");
  const auto absolute = run_command("cd " + shell_quote(dir) + " && " + cli("cut --result alone/deeper/city.gpkg --eps 1 -q --json -o alone/cut.gpkg"));
  ASSERT_EQ(absolute.exit_code, 0) << absolute.err;
  const auto absolute_report = nlohmann::json::parse(absolute.out);
  for (const char* role : {"buildings", "raster"}) {
    EXPECT_EQ(absolute_report["cut"]["inputs"][role]["found"], "absolute") << role;
    EXPECT_EQ(absolute_report["cut"]["inputs"][role]["path"], run_row(result, std::string("input.") + role + ".absolute")) << role;
  }
  EXPECT_FALSE(absolute_report["cut"]["inputs"].contains("parcels"));

  // An older result (no relative or absolute rows): the build's paths, from where it ran.
  const std::string older = project + "/out/older.gpkg";
  fs::copy_file(result, older);
  ASSERT_EQ(run_command("sqlite3 " + shell_quote(older) + " \"DELETE FROM run WHERE key LIKE 'input.%.relative' OR key LIKE 'input.%.absolute'\"").exit_code, 0);
  ASSERT_EQ(run_row(older, "input.buildings.absolute"), "(none)");
  const auto as_recorded = run_command("cd " + shell_quote(project) + " && " + cli("cut --result out/older.gpkg --eps 1 -q --json -o out/older-cut.gpkg"));
  ASSERT_EQ(as_recorded.exit_code, 0) << as_recorded.err;
  EXPECT_EQ(nlohmann::json::parse(as_recorded.out)["cut"]["inputs"]["buildings"], nlohmann::json({{"path", "data/atlanta.gpkg"}, {"found", "as_recorded"}}));
  const auto elsewhere = run_command("cd " + shell_quote(dir) + " && " + cli("cut --result project/out/older.gpkg --eps 1 -q -o older-cut.gpkg"));
  EXPECT_EQ(elsewhere.exit_code, 1);
  EXPECT_NE(elsewhere.err.find("run the cut in the directory the build ran in"), std::string::npos) << elsewhere.err;

  // The result and its inputs moved together: the absolute paths are gone, the relative hold,
  // from any working directory; the summary says which path was read.
  fs::rename(project, moved);
  ASSERT_FALSE(fs::exists(run_row(moved + "/out/city.gpkg", "input.buildings.absolute")));
  const auto relative = run_command("cd / && " + cli("cut --result " + shell_quote(moved + "/out/city.gpkg") + " --eps 1 -q --json -o " +
                                                    shell_quote(moved + "/out/cut.gpkg")));
  ASSERT_EQ(relative.exit_code, 0) << relative.err;
  const auto relative_report = nlohmann::json::parse(relative.out);
  EXPECT_EQ(relative_report["cut"]["inputs"]["buildings"], nlohmann::json({{"path", moved + "/data/atlanta.gpkg"}, {"found", "relative"}}));
  EXPECT_EQ(relative_report["cut"]["inputs"]["raster"], nlohmann::json({{"path", moved + "/data/atlanta.tif"}, {"found", "relative"}}));
  EXPECT_EQ(relative_report["dictionary"]["structures"], absolute_report["dictionary"]["structures"]);
  EXPECT_EQ(layer_dump(moved + "/out/cut.gpkg", "instances"), layer_dump(dir + "/alone/cut.gpkg", "instances"));
  // The cut records its own inputs relative to itself, so a cut of the cut finds them too.
  EXPECT_EQ(run_row(moved + "/out/cut.gpkg", "input.buildings.relative"), "../data/atlanta.gpkg");
  const auto summary = run_command("cd " + shell_quote(dir) + " && " + cli("cut --result moved/out/city.gpkg --eps 1 -q -o moved/out/cut2.gpkg"));
  ASSERT_EQ(summary.exit_code, 0) << summary.err;
  EXPECT_NE(summary.out.find("buildings read from moved/data/atlanta.gpkg (relative to the result)"), std::string::npos) << summary.out;
  EXPECT_NE(summary.out.find("raster read from moved/data/atlanta.tif (relative to the result)"), std::string::npos) << summary.out;

  // The result alone, and its inputs moved away from the absolute paths: found neither way.
  const auto lost = run_command(cli("cut --result " + shell_quote(dir + "/alone/deeper/city.gpkg") + " --eps 1 -q -o " + shell_quote(dir + "/lost.gpkg")));
  EXPECT_EQ(lost.exit_code, 1);
  EXPECT_NE(lost.err.find("is found neither relative to it ('" + dir + "/alone/data/atlanta.gpkg') nor at '" + project + "/data/atlanta.gpkg'"),
            std::string::npos) << lost.err;
  EXPECT_FALSE(fs::exists(dir + "/lost.gpkg"));
}

// A cut after a build that wrote its HTML page: the cut neither trips over that page nor
// writes over it, and writes a page of its own only when given --html.
TEST_F(Cli, CutOwnsItsOutputsAfterABuildWithAReport) {
  const std::string input = dir + "/bubenec.gpkg", built = dir + "/built.gpkg", page = dir + "/built.html";
  fs::copy_file(sample_data("bubenec.gpkg"), input);
  const std::string g = shell_quote(input);
  ASSERT_EQ(run_command(cli("build --parcels " + g + " --parcels-layer plots --buildings " + g + " --buildings-layer buildings --eps 1 -q -o " +
                            shell_quote(built) + " --html " + shell_quote(page))).exit_code, 0);
  ASSERT_TRUE(fs::exists(page));
  const std::string page_digest = urbandict::test::digest(page);
  auto html_files = [&] {
    std::set<std::string> found;
    for (const auto& entry : fs::directory_iterator(dir))
      if (entry.path().extension() == ".html") found.insert(entry.path().filename().string());
    return found;
  };

  // No --html: no page, and the build's is neither refused as existing nor replaced, with or
  // without --overwrite.
  const auto plain = run_command(cli("cut --result " + shell_quote(built) + " --eps 0.5 -o " + shell_quote(dir + "/cut.gpkg") + " -q --json"));
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_FALSE(nlohmann::json::parse(plain.out).contains("report")) << plain.out;
  const auto again = run_command(cli("cut --result " + shell_quote(built) + " --eps 0.5 -o " + shell_quote(dir + "/cut.gpkg") + " -q --overwrite"));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(again.out.find("report "), std::string::npos) << again.out;
  EXPECT_EQ(html_files(), std::set<std::string>{"built.html"});
  EXPECT_EQ(urbandict::test::digest(page), page_digest);

  // --html: the cut's own page, of the cut's dictionary.
  const std::string cut_page = dir + "/cut.html";
  const auto with_page = run_command(cli("cut --result " + shell_quote(built) + " --eps 0.5 -o " + shell_quote(dir + "/cut2.gpkg") + " -q --json --html " +
                                         shell_quote(cut_page)));
  ASSERT_EQ(with_page.exit_code, 0) << with_page.err;
  const auto report = nlohmann::json::parse(with_page.out);
  EXPECT_EQ(report["report"]["path"], cut_page);
  EXPECT_EQ(report["report"]["bytes"], static_cast<std::int64_t>(fs::file_size(cut_page)));
  EXPECT_EQ(report["report"]["words"], report["dictionary"]["words"]);
  EXPECT_EQ(html_files(), (std::set<std::string>{"built.html", "cut.html"}));
  EXPECT_EQ(urbandict::test::digest(page), page_digest);

  // The cut's --html follows the output rules: an existing page needs --overwrite.
  const auto exists = run_command(cli("cut --result " + shell_quote(built) + " --eps 0.5 -o " + shell_quote(dir + "/cut3.gpkg") + " -q --html " +
                                      shell_quote(page)));
  EXPECT_EQ(exists.exit_code, 1);
  EXPECT_NE(exists.err.find("exists"), std::string::npos) << exists.err;
  EXPECT_FALSE(fs::exists(dir + "/cut3.gpkg"));
  EXPECT_EQ(urbandict::test::digest(page), page_digest);
}

TEST_F(Cli, OutputRulesAndFormats) {
  const std::string out = dir + "/o.gpkg";
  ASSERT_EQ(run_command(cli("build " + bubenec_inputs() + " --eps 1 -q -o " + shell_quote(out))).exit_code, 0);
  const auto again = run_command(cli("build " + bubenec_inputs() + " --eps 1 -q -o " + shell_quote(out)));
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_NE(again.err.find("exists; give overwrite"), std::string::npos) << again.err;
  EXPECT_EQ(run_command(cli("build " + bubenec_inputs() + " --eps 1 -q --overwrite -o " + shell_quote(out))).exit_code, 0);
  // Never over an input, even when asked to overwrite.
  const auto over_input = run_command(cli("build " + bubenec_inputs() + " --eps 1 -q --overwrite -o " + shell_quote(sample_data("bubenec.gpkg"))));
  EXPECT_EQ(over_input.exit_code, 1);
  EXPECT_NE(over_input.err.find("is one of the inputs"), std::string::npos) << over_input.err;
  const auto one_layer = run_command(cli("build " + bubenec_inputs() + " --eps 1 -q -o " + shell_quote(dir + "/o.geojson")));
  EXPECT_EQ(one_layer.exit_code, 1);
  EXPECT_NE(one_layer.err.find("use .gpkg"), std::string::npos) << one_layer.err;
  const auto no_dir = run_command(cli("build " + bubenec_inputs() + " --eps 1 -q -o " + shell_quote(dir + "/missing/o.gpkg")));
  EXPECT_EQ(no_dir.exit_code, 1);
  EXPECT_NE(no_dir.err.find("does not exist"), std::string::npos) << no_dir.err;
  const std::string spatialite = dir + "/o.sqlite";
  ASSERT_EQ(run_command(cli("build " + bubenec_inputs() + " --eps 1 -q -o " + shell_quote(spatialite))).exit_code, 0);
  GDALAllRegister();
  GDALDataset* ds = GDALDataset::Open(spatialite.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY);
  ASSERT_NE(ds, nullptr);
  EXPECT_STREQ(ds->GetDriver()->GetDescription(), "SQLite");
  EXPECT_EQ(ds->GetLayerByName("structures")->GetFeatureCount(), 406);
  GDALClose(ds);
  // Nothing but the outputs in the directory: no temporary files.
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 2u);
}

TEST_F(Cli, BadCommandLinesExitTwo) {
  const std::string out = shell_quote(dir + "/x.gpkg");
  const struct { std::string args, says; } cases[] = {
      {"build " + bubenec_inputs() + " -o " + out, "--eps is required"},
      {"build " + bubenec_inputs() + " --eps abc -o " + out, "'abc' is not a number"},
      {"build " + bubenec_inputs() + " --eps -1 -o " + out, "parameters.eps: must be greater than 0"},
      {"build " + bubenec_inputs() + " --eps 1 --min-area -5 -o " + out, "parameters.min_area_m2: must be at least 0"},
      {"inspect --parcels a.gpkg --colour red", "colour"},
      {"inspect --buildings b.gpkg --height-field h --floors-field f", "only one of height_field, floors_field"},
      {"inspect", "at least one of parcels, buildings"},
      {"", "A subcommand is required"},
  };
  for (const auto& c : cases) {
    const auto r = run_command(cli(c.args));
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_NE((r.err + r.out).find(c.says), std::string::npos) << c.args << "\n" << r.err;
  }
  EXPECT_FALSE(fs::exists(dir + "/x.gpkg"));
}

TEST_F(Cli, BadInputsExitOneNamingTheProblem) {
  const struct { std::string args, says; } cases[] = {
      {"--parcels " + shell_quote(test_data("nowhere.gpkg")), "does not exist"},
      {"--parcels " + shell_quote(sample_data("bubenec.gpkg")) + " --parcels-layer roads", "has no layer 'roads'"},
      {"--parcels " + shell_quote(test_data("bad/plots_nocrs.shp")), "declares no CRS"},
      {"--parcels " + shell_quote(test_data("bad/plot_points.gpkg")), "holds Point geometries"},
      {"--parcels " + shell_quote(test_data("bad/corrupt.gpkg")), "cannot be opened"},
      {"--parcels " + shell_quote(test_data("bad/not_a_dataset.gpkg")), "cannot be opened"},
      {"--buildings " + shell_quote(sample_data("alexandria.gpkg")) + " --height-field storeys", "has no field 'storeys'"},
      {"--buildings " + shell_quote(sample_data("alexandria.gpkg")) + " --raster " + shell_quote(test_data("bad/corrupt.gpkg")), "cannot be opened as a raster"},
  };
  for (const auto& c : cases) {
    const auto r = run_command(cli("inspect -q " + c.args));
    EXPECT_EQ(r.exit_code, 1) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << c.args << "\n" << r.err;
  }
  // With a CRS assumed, the same file is fine.
  EXPECT_EQ(run_command(cli("inspect -q --parcels " + shell_quote(test_data("bad/plots_nocrs.shp")) + " --assume-crs EPSG:3857")).exit_code, 0);
}

TEST_F(Cli, TargetAndCrsAreCheckedBeforeAnyWork) {
  const std::string out = dir + "/taken.gpkg";
  std::ofstream(out) << "occupied";
  // The output is refused before the (missing) input is even looked at.
  const auto taken = run_command(cli("build -q --parcels " + shell_quote(test_data("nowhere.gpkg")) + " --eps 1 -o " + shell_quote(out)));
  EXPECT_EQ(taken.exit_code, 1);
  EXPECT_NE(taken.err.find("exists; give overwrite (--overwrite)"), std::string::npos) << taken.err;
  const auto bad_crs = run_command(cli("inspect -q " + bubenec_inputs() + " --assume-crs EPSG:99999"));
  EXPECT_EQ(bad_crs.exit_code, 2) << bad_crs.err;
  EXPECT_NE(bad_crs.err.find("parameters.assume_crs: 'EPSG:99999' is not a CRS"), std::string::npos) << bad_crs.err;
}

TEST_F(Cli, BuildingsOnNoParcelAreCountedAsRejectedNotAccepted) {
  const auto r = run_command(cli("inspect -q --json --parcels " + shell_quote(sample_data("bubenec.gpkg")) + " --parcels-layer plots --buildings " +
                                 shell_quote(test_data("bad/buildings_outside.gpkg")) + " --buildings-layer buildings"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto b = nlohmann::json::parse(r.out)["inputs"]["buildings"];
  EXPECT_EQ(b["features"], 6);
  EXPECT_EQ(b["accepted"], 3);
  EXPECT_EQ(b["rejected"], 3);
  EXPECT_EQ(b["on_no_parcel"], 3);
}

TEST_F(Cli, CompareTwoStructures) {
  const std::string tenerife = "--parcels " + shell_quote(sample_data("tenerife.gpkg")) + " --parcels-layer parcels";
  const auto self = run_command(cli("compare -q --json " + tenerife + " --fid-a 1 --fid-b 1"));
  ASSERT_EQ(self.exit_code, 0) << self.err;
  const auto same = nlohmann::json::parse(self.out)["comparison"];
  EXPECT_LT(same["distance"].get<double>(), 1e-3);
  const auto text = run_command(cli("compare -q " + tenerife + " --fid-a 1 --fid-b 2 --mirror --error-units relative"));
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("relative to the mean radius"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("rotation"), std::string::npos) << text.out;
  const auto missing = run_command(cli("compare -q " + tenerife + " --fid-a 1 --fid-b 99999"));
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("parameters.fid_b: no parcels feature has FID 99999"), std::string::npos) << missing.err;
  const auto rejected = run_command(cli("compare -q --parcels " + shell_quote(sample_data("bubenec.gpkg")) + " --parcels-layer plots --fid-a 1 --fid-b 169"));
  EXPECT_EQ(rejected.exit_code, 1);
  EXPECT_NE(rejected.err.find("was rejected (below_min_area"), std::string::npos) << rejected.err;
  // With the Atlanta image the image term joins: zero for a footprint against itself.
  const std::string atlanta = "--buildings " + shell_quote(sample_data("atlanta.gpkg")) + " --raster " + shell_quote(sample_data("atlanta.tif"));
  const auto imaged = run_command(cli("compare -q --json " + atlanta + " --fid-a 3 --fid-b 3"));
  ASSERT_EQ(imaged.exit_code, 0) << imaged.err;
  const auto image_self = nlohmann::json::parse(imaged.out)["comparison"];
  ASSERT_TRUE(image_self["image_term"].is_number()) << image_self;
  EXPECT_LT(image_self["image_term"].get<double>(), 1e-3);
  EXPECT_GT(image_self["a"]["image_coverage"].get<double>(), 0.5);
  const auto no_image = run_command(cli("compare -q --json " + atlanta + " --fid-a 3 --fid-b 4 --image-weight 0"));
  ASSERT_EQ(no_image.exit_code, 0) << no_image.err;
  EXPECT_TRUE(nlohmann::json::parse(no_image.out)["comparison"]["image_term"].is_null());
  const auto odd = run_command(cli("compare -q " + tenerife + " --fid-a 1 --fid-b 2 --angles 63"));
  EXPECT_EQ(odd.exit_code, 2);
  EXPECT_NE(odd.err.find("must be a multiple of 2"), std::string::npos) << odd.err;
}

TEST_F(Cli, NeighboursOfOneStructure) {
  const std::string plots = "--parcels " + shell_quote(sample_data("bubenec.gpkg")) + " --parcels-layer plots";
  const auto r = run_command(cli("neighbours -q --json " + plots + " --fid 10 --k 5"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto n = nlohmann::json::parse(r.out)["neighbours"];
  ASSERT_EQ(n["neighbours"].size(), 5u);
  EXPECT_LT(n["compares"].get<int>(), 405) << "the lower bound must prune some of the 405 candidates";
  double previous = 0;
  for (const auto& e : n["neighbours"]) {
    EXPECT_NE(e["source_fid"], 10);
    EXPECT_GE(e["distance"].get<double>(), previous);
    previous = e["distance"].get<double>();
  }
  // The nearest one's distance is what compare says for that pair.
  const auto first = n["neighbours"][0]["source_fid"].get<long long>();
  const auto c = run_command(cli("compare -q --json " + plots + " --fid-a 10 --fid-b " + std::to_string(first)));
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(c.out)["comparison"]["distance"].get<double>(), n["neighbours"][0]["distance"].get<double>());
  const auto text = run_command(cli("neighbours -q " + plots + " --fid 10 --k 3 --candidates size_window --window 20"));
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("3 nearest of structure 10"), std::string::npos) << text.out;
}

TEST_F(Cli, JsonReportMatchesItsSchema) {
  const std::string report = dir + "/report.json";
  const auto r = run_command(cli("build " + bubenec_inputs() + " --eps 1 -q --json -o " + shell_quote(dir + "/r.gpkg")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ofstream(report) << r.out;
  // An independent validator (Debian's python3-jsonschema) checks the report.
  const std::string check = "/usr/bin/python3 -c \"import json,sys,jsonschema; jsonschema.validate(json.load(open(sys.argv[1])), json.load(open(sys.argv[2])))\" " +
                            shell_quote(report) + " " + shell_quote(std::string(URBANDICT_SCHEMAS) + "/report.schema.json");
  const auto v = run_command(check);
  EXPECT_EQ(v.exit_code, 0) << v.err;
  const auto c = run_command(cli("compare -q --json --parcels " + shell_quote(sample_data("tenerife.gpkg")) + " --parcels-layer parcels --fid-a 1 --fid-b 2"));
  ASSERT_EQ(c.exit_code, 0) << c.err;
  std::ofstream(report) << c.out;
  const auto vc = run_command(check);
  EXPECT_EQ(vc.exit_code, 0) << vc.err;
  const auto nb = run_command(cli("neighbours -q --json --parcels " + shell_quote(sample_data("tenerife.gpkg")) + " --parcels-layer parcels --fid 1 --k 4 --mirror"));
  ASSERT_EQ(nb.exit_code, 0) << nb.err;
  std::ofstream(report) << nb.out;
  const auto vn = run_command(check);
  EXPECT_EQ(vn.exit_code, 0) << vn.err;
}

TEST_F(Cli, ReportOfAResultIsOneHtmlFileAndClearErrors) {
  const std::string result = dir + "/r.gpkg", page = dir + "/r.html";
  ASSERT_EQ(run_command(cli("build " + bubenec_inputs() + " --eps 1 -q -o " + shell_quote(result))).exit_code, 0);
  const auto r = run_command(cli("report -q --result " + shell_quote(result) + " --html " + shell_quote(page)));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("report     " + page + " ("), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("406 structures, 273 words, 36 word sites"), std::string::npos) << r.out;
  ASSERT_TRUE(fs::exists(page));
  // Nothing but the page, no temporary file left beside it.
  std::size_t files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) files += entry.is_regular_file() ? 1 : 0;
  EXPECT_EQ(files, 2u);
  // The JSON report matches its schema.
  const auto j = run_command(cli("report -q --json --overwrite --result " + shell_quote(result) + " --html " + shell_quote(page)));
  ASSERT_EQ(j.exit_code, 0) << j.err;
  const auto report = nlohmann::json::parse(j.out);
  EXPECT_EQ(report["report"]["words"], 273);
  EXPECT_EQ(report["report"]["bytes"], static_cast<std::int64_t>(fs::file_size(page)));
  EXPECT_EQ(report["inputs"]["result"]["files"][0]["sha256"], urbandict::test::digest(result));
  std::ofstream(dir + "/report.json") << j.out;
  const auto v = run_command("/usr/bin/python3 -c \"import json,sys,jsonschema; jsonschema.validate(json.load(open(sys.argv[1])), json.load(open(sys.argv[2])))\" " +
                             shell_quote(dir + "/report.json") + " " + shell_quote(std::string(URBANDICT_SCHEMAS) + "/report.schema.json"));
  EXPECT_EQ(v.exit_code, 0) << v.err;
  fs::remove(dir + "/report.json");
  // An existing page is kept without --overwrite; the result is never written over; a file
  // that is not a result says so and leaves no page.
  const auto exists = run_command(cli("report -q --result " + shell_quote(result) + " --html " + shell_quote(page)));
  EXPECT_EQ(exists.exit_code, 1);
  EXPECT_NE(exists.err.find("exists; give overwrite (--overwrite)"), std::string::npos) << exists.err;
  const auto over_input = run_command(cli("report -q --overwrite --result " + shell_quote(result) + " --html " + shell_quote(result)));
  EXPECT_EQ(over_input.exit_code, 1);
  EXPECT_NE(over_input.err.find("is one of the inputs"), std::string::npos) << over_input.err;
  const std::string other = dir + "/other.html";
  const auto not_result = run_command(cli("report -q --result " + shell_quote(sample_data("bubenec.gpkg")) + " --html " + shell_quote(other)));
  EXPECT_EQ(not_result.exit_code, 1);
  EXPECT_NE(not_result.err.find("is not a urbandict result"), std::string::npos) << not_result.err;
  EXPECT_FALSE(fs::exists(other));
  // build --html checks the page's target before any work, and never takes the output's name.
  const auto same = run_command(cli("build " + bubenec_inputs() + " --eps 1 -q --overwrite -o " + shell_quote(result) + " --html " + shell_quote(result)));
  EXPECT_EQ(same.exit_code, 1);
  EXPECT_NE(same.err.find("would be the output GeoPackage"), std::string::npos) << same.err;
}

// synthesize owns its outputs as cut does: after a build that wrote a page, no page unless
// --html is given (the build's is neither refused nor replaced), and --html writes its own page
// of the synthesis, published with the GeoPackage and following the output rules.
TEST_F(Cli, SynthesizeOwnsItsOutputsAndItsOptionalPage) {
  const std::string result = dir + "/style.gpkg", page = dir + "/style.html";
  ASSERT_EQ(run_command(cli("build " + bubenec_inputs() + " --eps 1 -q -o " + shell_quote(result) + " --html " + shell_quote(page))).exit_code, 0);
  const std::string page_digest = urbandict::test::digest(page);
  const std::string tenerife = "--parcels " + shell_quote(sample_data("tenerife.gpkg")) + " --parcels-layer parcels";
  auto synthesize = [&](const std::string& out, const std::string& extra) {
    return run_command(cli("synthesize -q --json --result " + shell_quote(result) + " " + tenerife + " --eps 2 --setback 0.5 -o " + shell_quote(dir + "/" + out) +
                           " " + extra));
  };
  auto html_files = [&] {
    std::set<std::string> found;
    for (const auto& entry : fs::directory_iterator(dir))
      if (entry.path().extension() == ".html") found.insert(entry.path().filename().string());
    return found;
  };
  const auto plain = synthesize("a.gpkg", "--overwrite");
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_FALSE(nlohmann::json::parse(plain.out).contains("report")) << plain.out;
  EXPECT_EQ(html_files(), std::set<std::string>{"style.html"});
  EXPECT_EQ(urbandict::test::digest(page), page_digest);

  const std::string own = dir + "/synthetic.html";
  const auto with_page = synthesize("b.gpkg", "--html " + shell_quote(own));
  ASSERT_EQ(with_page.exit_code, 0) << with_page.err;
  const auto report = nlohmann::json::parse(with_page.out);
  EXPECT_EQ(report["report"]["path"], own);
  EXPECT_EQ(report["report"]["bytes"], static_cast<std::int64_t>(fs::file_size(own)));
  std::ifstream page_file(own);
  const std::string text((std::istreambuf_iterator<char>(page_file)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("<h1>Synthesis: b.gpkg</h1>"), std::string::npos);
  EXPECT_NE(text.find("<tr><th>Parcels given a word</th><td>" + report["synthesis"]["fitted"].dump() + "</td></tr>"), std::string::npos) << text;
  EXPECT_EQ(html_files(), (std::set<std::string>{"style.html", "synthetic.html"}));

  // An existing page needs --overwrite, and then nothing is written at all.
  const auto exists = synthesize("c.gpkg", "--html " + shell_quote(page));
  EXPECT_EQ(exists.exit_code, 1);
  EXPECT_NE(exists.err.find("exists"), std::string::npos) << exists.err;
  EXPECT_FALSE(fs::exists(dir + "/c.gpkg"));
  EXPECT_EQ(urbandict::test::digest(page), page_digest);
}

// synthesize through the command line: a build's result and Tenerife's parcels in, its layers
// out (fields as layers.json declares them), a summary that adds up, a report its schema
// accepts, the same bytes twice, and a clear refusal of what is not a result.
TEST_F(Cli, SynthesizeWritesTheSyntheticCity) {
  const std::string result = dir + "/style.gpkg";
  ASSERT_EQ(run_command(cli("build " + bubenec_inputs() + " --eps 1 -q -o " + shell_quote(result))).exit_code, 0);
  const std::string tenerife = "--parcels " + shell_quote(sample_data("tenerife.gpkg")) + " --parcels-layer parcels";
  const std::string out = dir + "/synthetic.gpkg";
  const auto r = run_command(cli("synthesize -q --result " + shell_quote(result) + " " + tenerife + " --eps 2 --setback 0.5 -o " + shell_quote(out)));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("of 186 parcels fitted with"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("setback 0.5 m"), std::string::npos) << r.out;
  std::ifstream schema_file(std::string(URBANDICT_SCHEMAS) + "/layers.json");
  const auto schema = nlohmann::json::parse(schema_file);
  GDALAllRegister();
  GDALDataset* ds = GDALDataset::Open(out.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY);
  ASSERT_NE(ds, nullptr);
  GIntBig parcels = 0;
  for (const char* name : {"synthetic_parcels", "synthetic_buildings", "unfitted", "rejected", "run"}) {
    OGRLayer* layer = ds->GetLayerByName(name);
    ASSERT_NE(layer, nullptr) << name;
    const auto& fields = schema["layers"][name]["fields"];
    ASSERT_EQ(layer->GetLayerDefn()->GetFieldCount(), static_cast<int>(fields.size())) << name;
    for (std::size_t i = 0; i < fields.size(); ++i)
      EXPECT_EQ(layer->GetLayerDefn()->GetFieldDefn(static_cast<int>(i))->GetNameRef(), fields[i]["name"].get<std::string>()) << name;
    if (layer->GetGeomType() != wkbNone) {
      EXPECT_STREQ(layer->GetSpatialRef()->GetAuthorityCode(nullptr), "32628") << name;
    }
    if (std::string(name) == "synthetic_parcels" || std::string(name) == "unfitted") parcels += layer->GetFeatureCount();
  }
  EXPECT_EQ(parcels, 186);
  EXPECT_GT(ds->GetLayerByName("synthetic_parcels")->GetFeatureCount(), 0);
  EXPECT_GT(ds->GetLayerByName("unfitted")->GetFeatureCount(), 0);
  GDALClose(ds);

  const auto j = run_command(cli("synthesize -q --json --result " + shell_quote(result) + " " + tenerife + " --eps 2 --setback 0.5 -o " +
                                 shell_quote(dir + "/again.gpkg")));
  ASSERT_EQ(j.exit_code, 0) << j.err;
  const std::string report = dir + "/synthesis.json";
  std::ofstream(report) << j.out;
  const auto v = run_command("/usr/bin/python3 -c \"import json,sys,jsonschema; jsonschema.validate(json.load(open(sys.argv[1])), json.load(open(sys.argv[2])))\" " +
                             shell_quote(report) + " " + shell_quote(std::string(URBANDICT_SCHEMAS) + "/report.schema.json"));
  EXPECT_EQ(v.exit_code, 0) << v.err;
  const auto parsed = nlohmann::json::parse(j.out);
  EXPECT_EQ(parsed["synthesis"]["fitted"].get<int>() + parsed["synthesis"]["unfitted"].get<int>(), 186);
  EXPECT_EQ(parsed["inputs"]["result"]["path"], result);
  // Same request, same bytes (the output path is in the run table: the same path again).
  const std::string first = urbandict::test::digest(out);
  fs::remove(out);
  ASSERT_EQ(run_command(cli("synthesize -q --result " + shell_quote(result) + " " + tenerife + " --eps 2 --setback 0.5 -o " + shell_quote(out))).exit_code, 0);
  EXPECT_EQ(urbandict::test::digest(out), first);

  const auto not_result = run_command(cli("synthesize -q --result " + shell_quote(sample_data("tenerife.gpkg")) + " " + tenerife + " -o " +
                                          shell_quote(dir + "/never.gpkg")));
  EXPECT_EQ(not_result.exit_code, 1);
  EXPECT_NE(not_result.err.find("tenerife.gpkg' is not a urbandict result"), std::string::npos) << not_result.err;
  EXPECT_FALSE(fs::exists(dir + "/never.gpkg"));
  const auto over_result = run_command(cli("synthesize -q --overwrite --result " + shell_quote(result) + " " + tenerife + " -o " + shell_quote(result)));
  EXPECT_EQ(over_result.exit_code, 1);
  EXPECT_NE(over_result.err.find("is one of the inputs"), std::string::npos) << over_result.err;
  const auto no_result = run_command(cli("synthesize -q " + tenerife + " -o " + shell_quote(dir + "/never.gpkg")));
  EXPECT_EQ(no_result.exit_code, 2);
  EXPECT_NE(no_result.err.find("--result is required"), std::string::npos) << no_result.err;
}

TEST_F(Cli, LibraryExportsOnlyTheCApi) {
  const auto r = run_command("nm -D --defined-only " + shell_quote(URBANDICT_LIBRARY) + " | awk '{print $3}' | grep -v '^ud_' | grep -v '^$'");
  EXPECT_EQ(r.out, "") << "symbols other than ud_* are exported";
  const auto all = run_command("nm -D --defined-only " + shell_quote(URBANDICT_LIBRARY));
  EXPECT_NE(all.out.find("ud_run"), std::string::npos);
}

TEST_F(Cli, HelpComesFromTheSchema) {
  const auto r = run_command(cli("build --help"));
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("--storey-height"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Height of one storey in metres"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[default: 3.0]"), std::string::npos) << r.out;
}

// ------------------------------------------------------------------ no output on an input

// Every file of the input set of each source, sidecars included (a Shapefile's .shx/.dbf/.prj/
// .cpg, a raster's .ovr and .aux.xml, a GeoPackage's -wal/-shm, present or not, and a hard
// link to one), named as every output of the commands that read it: each run is refused
// before anything is written, and every file stays byte-identical, nothing appears.
TEST_F(Cli, NoOutputLandsOnAnInputOrItsSidecars) {
  for (const char* ext : {".shp", ".shx", ".dbf", ".prj", ".cpg"})
    fs::copy_file(test_data(std::string("alexandria_buildings_ftus") + ext), dir + "/parcels" + ext);
  // A raster with external overviews (.ovr) and statistics (.aux.xml) beside it.
  ASSERT_EQ(run_command("gdal_translate -q " + shell_quote(sample_data("alexandria_hag.tif")) + " " + shell_quote(dir + "/hag.tif")).exit_code, 0);
  ASSERT_EQ(run_command("gdaladdo -q -ro " + shell_quote(dir + "/hag.tif") + " 2").exit_code, 0);
  ASSERT_EQ(run_command("gdalinfo -stats " + shell_quote(dir + "/hag.tif") + " > /dev/null").exit_code, 0);
  ASSERT_TRUE(fs::exists(dir + "/hag.tif.ovr") && fs::exists(dir + "/hag.tif.aux.xml"));
  const std::string build = "build -q --parcels " + shell_quote(dir + "/parcels.shp") + " --raster " + shell_quote(dir + "/hag.tif") + " --eps 1";
  const std::string result = dir + "/result.gpkg";
  ASSERT_EQ(run_command(cli(build + " -o " + shell_quote(result))).exit_code, 0);
  fs::create_hard_link(dir + "/parcels.dbf", dir + "/linked.gpkg");
  const auto before = urbandict::test::digest_tree(dir);
  std::vector<std::string> build_inputs, result_files = {result, result + "-wal", result + "-shm", result + "-journal"};
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.path() != result) build_inputs.push_back(entry.path().string());
  ASSERT_EQ(build_inputs.size(), 9u);  // 5 of the Shapefile, 3 of the raster, the link
  std::vector<std::string> refused;
  auto expect_refused = [&](const std::string& args, const std::string& target) {
    const auto r = run_command(cli(args));
    refused.push_back(target);
    EXPECT_EQ(r.exit_code, 1) << args << "\n" << r.err;
    EXPECT_NE(r.err.find("is one of the inputs"), std::string::npos) << args << "\n" << r.err;
  };
  const std::string out = dir + "/new.gpkg";
  for (const auto& f : build_inputs) {
    expect_refused(build + " --overwrite -o " + shell_quote(out) + " --html " + shell_quote(f), f);
    if (fs::path(f).extension() == ".gpkg") expect_refused(build + " --overwrite -o " + shell_quote(f), f);
  }
  for (const auto& f : result_files) {
    expect_refused("report -q --overwrite --result " + shell_quote(result) + " --html " + shell_quote(f), f);
  }
  expect_refused("export -q --overwrite --result " + shell_quote(result) + " --format gpkg -o " + shell_quote(result), result);
  // An export whose file, or a sidecar it writes, would be the result: a result named like
  // the CSV export's .prj, exported beside it.
  fs::copy_file(result, dir + "/dictionary.prj");
  expect_refused("export -q --overwrite --result " + shell_quote(dir + "/dictionary.prj") + " --format csv -o " + shell_quote(dir + "/dictionary.csv"),
                 dir + "/dictionary.prj");
  fs::remove(dir + "/dictionary.prj");
  EXPECT_EQ(before, urbandict::test::digest_tree(dir)) << "an input changed, or a file appeared";
  EXPECT_FALSE(fs::exists(out));
  RecordProperty("refused", static_cast<int>(refused.size()));
}

// A directory export writes only into a new or empty directory, or one an earlier export wrote
// (its manifest, urbandict-export.json, lists the files it may replace). A directory of the
// user's, holding the result and notes, is refused with or without --overwrite and stays byte
// for byte; in an export's directory the user's own files stay, and a file of the user's under
// a name the export writes is never replaced.
TEST_F(Cli, DirectoryExportWritesOnlyItsOwnFiles) {
  const std::string mine = dir + "/mine";
  fs::create_directory(mine);
  const std::string result = mine + "/city.gpkg";
  ASSERT_EQ(run_command(cli("build " + bubenec_inputs() + " --eps 1 -q -o " + shell_quote(result))).exit_code, 0);
  std::ofstream(mine + "/notes.txt") << "the user's notes";
  const auto before = urbandict::test::digest_tree(mine);
  const std::string export_all = "export -q --result " + shell_quote(result) + " --format geojson --layers all -o ";
  for (const std::string overwrite : {"", " --overwrite"}) {
    const auto refused = run_command(cli(export_all + shell_quote(mine) + overwrite));
    EXPECT_EQ(refused.exit_code, 1) << refused.err;
    EXPECT_NE(refused.err.find("holds other files and no earlier urbandict export"), std::string::npos) << refused.err;
  }
  EXPECT_EQ(urbandict::test::digest_tree(mine), before) << "the user's directory changed";

  const std::string out = dir + "/out";
  ASSERT_EQ(run_command(cli(export_all + shell_quote(out))).exit_code, 0);
  std::ofstream(out + "/notes.txt") << "the user's notes";
  const std::string notes_digest = urbandict::test::digest(out + "/notes.txt");
  // An export's directory, no --overwrite: refused, nothing written.
  const auto again = run_command(cli(export_all + shell_quote(out)));
  EXPECT_EQ(again.exit_code, 1) << again.err;
  EXPECT_NE(again.err.find("holds an earlier export; give overwrite"), std::string::npos) << again.err;
  for (int round = 0; round < 2; ++round) {  // each replaces the earlier export's files
    const auto r = run_command(cli(export_all + shell_quote(out) + " --overwrite"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(urbandict::test::digest(out + "/notes.txt"), notes_digest);
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(out)) names.insert(e.path().filename().string());
    EXPECT_TRUE(names.count("dictionary.geojson") && names.count("dictionary.qml") && names.count("run.geojson")) << round;
    for (const auto& name : names)
      EXPECT_TRUE(name == "notes.txt" || name == "urbandict-export.json" || fs::path(name).extension() == ".geojson" || fs::path(name).extension() == ".qml")
          << "unexpected " << name;
    std::ifstream in(out + "/urbandict-export.json");
    const auto manifest = nlohmann::json::parse(in);
    std::set<std::string> listed(manifest["files"].begin(), manifest["files"].end());
    names.erase("notes.txt");
    names.erase("urbandict-export.json");
    EXPECT_EQ(listed, names) << round;
  }
  GDALAllRegister();
  GDALDataset* ds = GDALDataset::Open((out + "/dictionary.geojson").c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY);
  ASSERT_NE(ds, nullptr);
  EXPECT_EQ(ds->GetLayer(0)->GetFeatureCount(), 273);
  GDALClose(ds);

  // A file of the user's under a name the export writes, not in the manifest: refused, kept.
  const std::string part = dir + "/part";
  ASSERT_EQ(run_command(cli(export_all + shell_quote(part))).exit_code, 0);
  fs::remove(part + "/dictionary.geojson");
  std::ifstream in(part + "/urbandict-export.json");
  auto manifest = nlohmann::json::parse(in);
  in.close();
  nlohmann::json files = nlohmann::json::array();
  for (const auto& f : manifest["files"])
    if (f != "dictionary.geojson") files.push_back(f);
  manifest["files"] = files;
  std::ofstream(part + "/urbandict-export.json") << manifest.dump();
  std::ofstream(part + "/dictionary.geojson") << "the user's own file";
  const auto part_before = urbandict::test::digest_tree(part);
  const auto clash = run_command(cli(export_all + shell_quote(part) + " --overwrite"));
  EXPECT_EQ(clash.exit_code, 1) << clash.err;
  EXPECT_NE(clash.err.find("dictionary.geojson' exists and is not a file an earlier export wrote"), std::string::npos) << clash.err;
  EXPECT_EQ(urbandict::test::digest_tree(part), part_before);
  // A manifest naming a path outside the directory is no manifest of this tool's.
  std::ofstream(part + "/urbandict-export.json") << R"({"files": ["../mine/notes.txt"]})";
  const auto forged = run_command(cli(export_all + shell_quote(part) + " --overwrite"));
  EXPECT_EQ(forged.exit_code, 1) << forged.err;
  EXPECT_NE(forged.err.find("no earlier urbandict export"), std::string::npos) << forged.err;
}

// A city on the antimeridian, in longitude/latitude: the Bubeneč sample moved to 180° E, once
// with the longitudes past 180 as they run (179.994 to 180.006), once with each feature wrapped
// into [-180, 180] by its centroid, as many data sets hold such a place. Every instance is
// written on its structure's side of the line (none spans the world), the sites are measured
// across it, and the 3D export picks the UTM zone there (60 or 1), not that of longitude 0.
TEST_F(Cli, ACityOnTheAntimeridianStaysOnItsSide) {
  const std::string lonlat = dir + "/lonlat.gpkg";
  for (const std::string layer : {"plots", "buildings"})
    ASSERT_EQ(run_command("ogr2ogr -q -f GPKG -update -append " + shell_quote(lonlat) + " " + shell_quote(sample_data("bubenec.gpkg")) + " " + layer +
                          " -t_srs EPSG:4326 -nln " + layer).exit_code, 0);
  const std::map<std::string, std::string> placements = {
      {"past", "ShiftCoords(geom, 165.596, 0)"},
      {"wrapped", "CASE WHEN ST_X(ST_Centroid(geom)) > 14.404 THEN ShiftCoords(geom, 165.596 - 360, 0) ELSE ShiftCoords(geom, 165.596, 0) END"}};
  for (const auto& [name, moved] : placements) {
    const std::string city = dir + "/" + name + ".gpkg", result = dir + "/" + name + "-result.gpkg";
    for (const std::string layer : {"plots", "buildings"})
      ASSERT_EQ(run_command("ogr2ogr -q -f GPKG " + std::string(layer == "plots" ? "" : "-update ") + shell_quote(city) + " " + shell_quote(lonlat) + " -dialect sqlite -sql " +
                            shell_quote("SELECT " + moved + " AS geom FROM " + layer) + " -nln " + layer).exit_code, 0) << name;
    const auto built = run_command(cli("build -q --json --parcels " + shell_quote(city) + " --parcels-layer plots --buildings " + shell_quote(city) +
                                       " --buildings-layer buildings --eps 1 -o " + shell_quote(result)));
    ASSERT_EQ(built.exit_code, 0) << built.err;
    // Each instance beside its structure: its extent a few metres wide, its centre within
    // 30 m of the structure's (a ten-thousandth of a degree of longitude here is 7 m).
    const auto q = run_command("ogrinfo -q -ro " + shell_quote(result) + " -sql " +
                               shell_quote("SELECT count(*) AS n, sum(ST_MaxX(i.geom) - ST_MinX(i.geom) > 0.01) AS wide, "
                                           "sum(abs((ST_MinX(i.geom) + ST_MaxX(i.geom)) - (ST_MinX(s.geom) + ST_MaxX(s.geom))) / 2 > 0.0004) AS away, "
                                           "sum(ST_MinX(i.geom) < 0) AS west FROM instances i JOIN structures s ON s.structure_id = i.structure_id"));
    ASSERT_EQ(q.exit_code, 0) << q.err;
    EXPECT_NE(q.out.find("n (Integer) = 406"), std::string::npos) << name << q.out;
    EXPECT_NE(q.out.find("wide (Integer) = 0"), std::string::npos) << name << ": an instance spans the world\n" << q.out;
    EXPECT_NE(q.out.find("away (Integer) = 0"), std::string::npos) << name << ": an instance is off its structure\n" << q.out;
    if (name == "past") EXPECT_NE(q.out.find("west (Integer) = 0"), std::string::npos) << q.out;
    else EXPECT_EQ(q.out.find("west (Integer) = 0"), std::string::npos) << "the wrapped city has structures west of the line\n" << q.out;
    // The word sites are metres apart, not an ocean: a cluster's radius stays a city block's.
    const auto report = nlohmann::json::parse(built.out);
    EXPECT_LT(report["dictionary"]["word_sites"]["mean_radius_m"].get<double>(), 500.0) << name << built.out;
    const auto exported = run_command(cli("export -q --json --default-height 10 --result " + shell_quote(result) + " --format cityjson -o " +
                                          shell_quote(dir + "/" + name + ".city.json")));
    ASSERT_EQ(exported.exit_code, 0) << exported.err;
    const auto section = nlohmann::json::parse(exported.out)["export"];
    const std::string zone = section["crs"]["authority"];
    EXPECT_TRUE(zone == "EPSG:32660" || zone == "EPSG:32601") << name << ": " << zone;
    EXPECT_LT(section["placement"]["max_residual_m"].get<double>(), 0.01) << name;
  }
}

// A height of 1e308 m, or a floors value near 2^63, is rejected at input (height_out_of_range,
// naming the value), never carried into the 3D exports as inf heights and null z.
TEST_F(Cli, AbsurdHeightsAreRejectedWithTheValue) {
  const std::string tall = dir + "/tall.gpkg";
  ASSERT_EQ(run_command("ogr2ogr -q -f GPKG " + shell_quote(tall) + " " + shell_quote(sample_data("alexandria.gpkg")) +
                        " -sql 'SELECT *, 3.0 AS floors FROM buildings LIMIT 20' -nln buildings").exit_code, 0);
  ASSERT_EQ(run_command("ogrinfo -q " + shell_quote(tall) + " -sql 'UPDATE buildings SET HEIGHT = 1e308, floors = 9.2e18 WHERE fid = 1'").exit_code, 0);
  for (const std::string field : {"--height-field HEIGHT", "--floors-field floors"}) {
    const auto r = run_command(cli("build -q --json --buildings " + shell_quote(tall) + " " + field + " --eps 1 --overwrite -o " + shell_quote(dir + "/out.gpkg")));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto report = nlohmann::json::parse(r.out);
    EXPECT_EQ(report["rejected"]["by_reason"]["height_out_of_range"], 1) << field;
    EXPECT_NE(report["rejected"]["examples"][0]["detail"].get<std::string>().find("is above the plausible 1000 m"), std::string::npos) << field;
    const auto city = run_command(cli("export -q --overwrite --result " + shell_quote(dir + "/out.gpkg") + " --format cityjson -o " + shell_quote(dir + "/city.json")));
    ASSERT_EQ(city.exit_code, 0) << city.err;
    std::ifstream in(dir + "/city.json");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(text.find("null"), std::string::npos) << field << ": a null in the CityJSON";
  }
}

}  // namespace

namespace {

// A run under `timeout`: an input that makes the tool wait shows as exit 124, not a hung test.
urbandict::test::command_result bounded(const std::string& args) { return run_command("timeout 60 " + cli(args)); }

}  // namespace

// A FIFO, a character device: GDAL opening one would wait for a writer forever (or read
// /dev/zero without end). Each input parameter refuses them at once, naming itself and the path.
TEST_F(Cli, SpecialFilesAreRefusedNotWaitedOn) {
  const std::string fifo = dir + "/pipe.gpkg";
  ASSERT_EQ(run_command("mkfifo " + shell_quote(fifo)).exit_code, 0);
  const std::string sample = shell_quote(sample_data("tenerife.gpkg"));
  const std::string out = " -o " + shell_quote(dir + "/out.gpkg");
  for (const std::string& special : {fifo, std::string("/dev/zero")}) {
    const std::string s = shell_quote(special);
    const std::vector<std::pair<std::string, std::string>> runs = {
        {"parcels", "inspect -q --parcels " + s},
        {"buildings", "build -q --buildings " + s + " --eps 1" + out},
        {"raster", "inspect -q --parcels " + sample + " --parcels-layer parcels --raster " + s},
        {"result", "export -q --result " + s + " --format geojson -o " + shell_quote(dir + "/out.geojson")},
        {"result", "cut -q --result " + s + " --words 5" + out},
        {"result", "report -q --result " + s + " --html " + shell_quote(dir + "/r.html")},
        {"result", "synthesize -q --result " + s + " --parcels " + sample + " --parcels-layer parcels" + out},
    };
    for (const auto& [parameter, args] : runs) {
      const auto r = bounded(args);
      EXPECT_EQ(r.exit_code, 1) << args << "\n" << r.err;
      const std::string kind = special == fifo ? "is a FIFO (named pipe), not a file" : "is a character device, not a file";
      EXPECT_NE(r.err.find(parameter + " '" + special + "' " + kind), std::string::npos) << args << "\n" << r.err;
    }
  }
  EXPECT_FALSE(fs::exists(dir + "/out.gpkg"));
}

// Every value read back from a result is checked: a result changed after urbandict wrote it
// gets an error naming the table, the row and the field, never "internal error: stod" nor a
// text read as 0.
TEST_F(Cli, ATamperedResultIsNamedByTableRowAndField) {
  const std::string built = dir + "/built.gpkg";
  const std::string g = shell_quote(sample_data("tenerife.gpkg"));
  const auto b = run_command(cli("build -q --parcels " + g + " --parcels-layer parcels --eps 1 -o " + shell_quote(built)));
  ASSERT_EQ(b.exit_code, 0) << b.err;
  struct tamper {
    std::string name, sql, args, says;
  };
  const std::vector<tamper> cases = {
      {"eps_text", "UPDATE run SET value = 'abc' WHERE key = 'metric.eps'", "cut -q --words 5 --result {r} -o {o}",
       "table 'run', row "},
      {"count_text", "UPDATE run SET value = 'many' WHERE key = 'count.structures'", "report -q --result {r} --html {o}.html",
       "('count.structures'), field 'value': 'many' is not a count"},
      {"parent_not_a_node", "UPDATE class_tree SET parent = 99999999 WHERE fid = (SELECT max(fid) FROM class_tree WHERE parent IS NOT NULL)",
       "cut -q --words 5 --result {r} -o {o}", "field 'parent': 99999999 is not a node of the tree"},
      {"field_text", "UPDATE dictionary SET max_error_m = 'abc' WHERE fid = (SELECT min(fid) FROM dictionary)",
       "report -q --result {r} --html {o}.html", "table 'dictionary', row "},
      {"request_eps_text", "UPDATE run SET value = replace(value, '\"eps\":1.0', '\"eps\":\"x\"') WHERE key = 'request'",
       "synthesize -q --result {r} --parcels " + g + " --parcels-layer parcels -o {o}", "parameters.eps"},
  };
  for (const auto& c : cases) {
    const std::string copy = dir + "/" + c.name + ".gpkg";
    fs::copy_file(built, copy);
    const auto u = run_command("ogrinfo -q " + shell_quote(copy) + " -sql " + shell_quote(c.sql));
    ASSERT_EQ(u.exit_code, 0) << c.name << ": " << u.err;
    std::string args = c.args;
    args.replace(args.find("{r}"), 3, shell_quote(copy));
    args.replace(args.find("{o}"), 3, shell_quote(dir + "/" + c.name + "_out.gpkg"));
    const auto r = bounded(args);
    EXPECT_EQ(r.exit_code, 1) << c.name << "\n" << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << c.name << "\n" << r.err;
    EXPECT_NE(r.err.find(copy), std::string::npos) << c.name << ": the file is not named\n" << r.err;
    EXPECT_EQ(r.err.find("internal error"), std::string::npos) << c.name << "\n" << r.err;
    EXPECT_FALSE(fs::exists(dir + "/" + c.name + "_out.gpkg")) << c.name;
    EXPECT_FALSE(fs::exists(dir + "/" + c.name + "_out.gpkg.html")) << c.name;
  }
  // The text eps and the text field name their field too.
  const auto eps = bounded("cut -q --words 5 --result " + shell_quote(dir + "/eps_text.gpkg") + " -o " + shell_quote(dir + "/x.gpkg"));
  EXPECT_NE(eps.err.find("('metric.eps'), field 'value': 'abc' is not a positive number"), std::string::npos) << eps.err;
  const auto field = bounded("report -q --result " + shell_quote(dir + "/field_text.gpkg") + " --html " + shell_quote(dir + "/x.html"));
  EXPECT_NE(field.err.find("field 'max_error_m': 'abc' is not a number"), std::string::npos) << field.err;
  // An export copies the layers: the text is named, not copied as the 0 OGR reads it as.
  for (const std::string& format : {std::string("geojson"), std::string("gpkg")}) {
    const std::string to = dir + "/export." + format;
    const auto e = bounded("export -q --result " + shell_quote(dir + "/field_text.gpkg") + " --format " + format + " -o " + shell_quote(to));
    EXPECT_EQ(e.exit_code, 1) << format << "\n" << e.err;
    EXPECT_NE(e.err.find("table 'dictionary', row "), std::string::npos) << format << "\n" << e.err;
    EXPECT_NE(e.err.find("field 'max_error_m': 'abc' is not a number"), std::string::npos) << format << "\n" << e.err;
    EXPECT_FALSE(fs::exists(to)) << format;
  }
}

// A layer name in another encoding than UTF-8 (here Latin-1 "café") is refused, naming the file
// and the name with its bad byte escaped, and the run leaves no output: the report was
// "internal error: [json.exception...]" after the GeoPackage was already published.
TEST_F(Cli, ANameThatIsNotUtf8IsRefusedAndLeavesNoOutput) {
  const std::string latin1 = dir + "/latin1.gpkg";
  ASSERT_EQ(run_command("ogr2ogr -q -f GPKG " + shell_quote(latin1) + " " + shell_quote(sample_data("tenerife.gpkg")) +
                        " parcels -nln \"$(printf 'caf\\351')\"").exit_code, 0);
  const std::string out_dir = dir + "/out";
  fs::create_directory(out_dir);
  for (const std::string& command : {"inspect -q --parcels " + shell_quote(latin1),
                                    "build -q --parcels " + shell_quote(latin1) + " --eps 1 -o " + shell_quote(out_dir + "/x.gpkg") +
                                        " --html " + shell_quote(out_dir + "/x.html")}) {
    const auto r = bounded(command);
    EXPECT_EQ(r.exit_code, 1) << command << "\n" << r.err;
    EXPECT_NE(r.err.find("parcels source '" + latin1 + "': its layer name 'caf\\xE9' is not UTF-8"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
  }
  EXPECT_TRUE(fs::is_empty(out_dir)) << "an output was left behind";

  // A field name in Latin-1 ("h\xF6he", renamed by SQLite itself, as an old tool would write
  // it): asked for in UTF-8 it is missing, and the fields on offer are named with the byte
  // escaped; a build that reads other fields of the layer succeeds, its report valid JSON.
  const std::string fields = dir + "/fields.gpkg";
  ASSERT_EQ(run_command("ogr2ogr -q -f GPKG " + shell_quote(fields) + " " + shell_quote(sample_data("alexandria.gpkg")) +
                        " -sql 'SELECT *, 3.0 AS floors FROM buildings LIMIT 30' -nln buildings").exit_code, 0);
  ASSERT_EQ(run_command("printf 'ALTER TABLE buildings RENAME COLUMN floors TO \"h\\366he\";' | sqlite3 " + shell_quote(fields)).exit_code, 0);
  const std::string buildings = " --parcels " + shell_quote(sample_data("alexandria.gpkg")) + " --buildings " + shell_quote(fields) +
                                " --buildings-layer buildings --eps 1 -q -o " + shell_quote(out_dir + "/y.gpkg");
  const auto missing = bounded("build --floors-field h\303\266he" + buildings);
  EXPECT_EQ(missing.exit_code, 1) << missing.err;
  EXPECT_NE(missing.err.find("has no field 'h\303\266he' (its fields: 'HEIGHT', 'SQMETERS', 'h\\xF6he')"), std::string::npos) << missing.err;
  EXPECT_TRUE(fs::is_empty(out_dir)) << "an output was left behind";
  const auto other = bounded("build --json --height-field HEIGHT" + buildings);
  ASSERT_EQ(other.exit_code, 0) << other.err;
  EXPECT_TRUE(nlohmann::json::accept(other.out)) << other.out;
}
