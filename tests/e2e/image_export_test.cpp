// urbandict export --format atlas | ortho on real imagery (the Atlanta scene) and on a
// synthetic city of textured copies: the orthophoto rebuilt from the word atlas against the
// original, measured here again with GDAL alone (not the engine's footprints or metrics); the
// same figures from the raster in another CRS and without its overviews; the outputs complete,
// the inputs unchanged, the same bytes each time.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gdal_priv.h>
#include <nlohmann/json.hpp>

#include "support/cli.hpp"
#include "support/test_support.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using urbandict::test::cli;
using urbandict::test::digest;
using urbandict::test::run_command;
using urbandict::test::sample_data;
using urbandict::test::shell_quote;

class ImageExport : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    GDALAllRegister();
    dir = new std::string(urbandict::test::scratch_dir("image-export"));
    const std::string atlanta = shell_quote(sample_data("atlanta.gpkg"));
    // eps 1 mm: every structure its own word, so the rebuild is the original but for resampling.
    ASSERT_EQ(run_command(cli("build -q --buildings " + atlanta + " --eps 0.001 -o " + shell_quote(path("identity.gpkg")))).exit_code, 0);
    ASSERT_EQ(run_command(cli("build -q --buildings " + atlanta + " --eps 4 -o " + shell_quote(path("few.gpkg")))).exit_code, 0);
    const auto made = run_command("/usr/bin/python3 " + shell_quote(std::string(URBANDICT_SOURCE_DIR) + "/tests/export/make_textured_copies.py") + " " +
                                  shell_quote(*dir));
    ASSERT_EQ(made.exit_code, 0) << made.err;
    const auto copies = run_command(cli("build -q --buildings " + shell_quote(path("copies.gpkg")) + " --eps 0.2 -o " + shell_quote(path("copies-result.gpkg"))));
    ASSERT_EQ(copies.exit_code, 0) << copies.err;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir);
    delete dir;
  }
  static std::string path(const std::string& name) { return *dir + "/" + name; }
  static json image_export(const std::string& result, const std::string& format, const std::string& raster, const std::string& out,
                           const std::string& more = "") {
    const auto r = run_command(cli("export -q --json --overwrite --result " + shell_quote(result) + " --format " + format + " --raster " +
                                   shell_quote(raster) + " -o " + shell_quote(out) + " " + more));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return r.exit_code == 0 ? json::parse(r.out)["export"]["image"] : json::object();
  }
  static std::string* dir;
};
std::string* ImageExport::dir = nullptr;

struct raster_pixels {
  int width = 0, height = 0;
  double geotransform[6] = {};
  std::string crs;
  std::vector<double> values;  // band 1
};

raster_pixels read_band(const std::string& file) {
  raster_pixels r;
  GDALDataset* ds = GDALDataset::Open(file.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY);
  if (ds == nullptr) return r;
  r.width = ds->GetRasterXSize();
  r.height = ds->GetRasterYSize();
  ds->GetGeoTransform(r.geotransform);
  if (const OGRSpatialReference* srs = ds->GetSpatialRef()) r.crs = srs->GetAuthorityCode(nullptr) != nullptr ? srs->GetAuthorityCode(nullptr) : "";
  r.values.resize(static_cast<std::size_t>(r.width) * static_cast<std::size_t>(r.height));
  if (ds->GetRasterBand(1)->RasterIO(GF_Read, 0, 0, r.width, r.height, r.values.data(), r.width, r.height, GDT_Float64, 0, 0, nullptr) != CE_None)
    r.values.clear();
  GDALClose(ds);
  return r;
}

// PSNR of the rebuilt image against the original over every pixel the rebuild filled (not
// nodata 0), with the data range of the original over those pixels: computed from the two
// files alone.
double independent_psnr(const raster_pixels& original, const raster_pixels& rebuilt, std::int64_t& pixels) {
  double lo = INFINITY, hi = -INFINITY, squared = 0;
  pixels = 0;
  for (std::size_t i = 0; i < rebuilt.values.size(); ++i)
    if (rebuilt.values[i] != 0 && original.values[i] != 0) {
      lo = std::min(lo, original.values[i]);
      hi = std::max(hi, original.values[i]);
    }
  for (std::size_t i = 0; i < rebuilt.values.size(); ++i)
    if (rebuilt.values[i] != 0 && original.values[i] != 0) {
      const double d = (rebuilt.values[i] - original.values[i]) / (hi - lo);
      squared += d * d;
      ++pixels;
    }
  return -10 * std::log10(squared / static_cast<double>(pixels));
}

// Identity: with every structure its own word, the rebuilt footprints are the original's
// pixels up to the two bilinear resamplings (the raster into each word's metric frame, and
// back onto the raster's grid), which blur the buildings' edges a little. At least 40 dB over
// the footprints: an RMS error under 1 % of the data range; every instance at least 30 dB (the
// smallest, a shed of some 70 pixels, is mostly edge).
TEST_F(ImageExport, EveryStructureItsOwnWordRebuildsTheOriginalPixels) {
  const std::string raster = sample_data("atlanta.tif");
  const std::string before = digest(raster);
  const json image = image_export(path("identity.gpkg"), "ortho", raster, path("identity.tif"));
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image["words"], 43);
  EXPECT_EQ(image["rebuilt"]["instances"], 43);
  EXPECT_EQ(image["rebuilt"]["unfilled"], 0);
  EXPECT_EQ(image["rebuilt"]["off_raster"], 0);
  EXPECT_GE(image["rebuilt"]["psnr_db"].get<double>(), 40.0);
  EXPECT_GE(image["rebuilt"]["ssim"].get<double>(), 0.98);
  EXPECT_LT(image["rebuilt"]["max_placement_residual_m"].get<double>(), 1e-6);

  const raster_pixels original = read_band(raster), rebuilt = read_band(path("identity.tif"));
  ASSERT_EQ(rebuilt.width, original.width);
  ASSERT_EQ(rebuilt.height, original.height);
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(rebuilt.geotransform[i], original.geotransform[i]) << i;
  EXPECT_EQ(rebuilt.crs, "32616");
  std::int64_t pixels = 0;
  const double psnr = independent_psnr(original, rebuilt, pixels);
  EXPECT_GE(psnr, 40.0);
  EXPECT_NEAR(psnr, image["rebuilt"]["psnr_db"].get<double>(), 1.0);
  EXPECT_NEAR(static_cast<double>(pixels), image["rebuilt"]["pixels"].get<double>(), 0.01 * static_cast<double>(pixels));
  // The footprints' pixels are about 4 % of the scene: the rest is nodata.
  EXPECT_LT(static_cast<double>(pixels), 0.06 * static_cast<double>(original.values.size()));

  std::ifstream csv(path("identity.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "structure_id,word_id,pixels,psnr_db,ssim");
  int rows = 0;
  while (std::getline(csv, line)) {
    ++rows;
    const double instance_psnr = std::stod(line.substr(line.find(',', line.find(',', line.find(',') + 1) + 1) + 1));
    EXPECT_GE(instance_psnr, 30.0) << line;
  }
  EXPECT_EQ(rows, 43);
  EXPECT_EQ(digest(raster), before) << "the raster was changed";
  for (const auto& entry : fs::directory_iterator(fs::path(raster).parent_path()))
    EXPECT_EQ(entry.path().string().find("atlanta.tif.aux"), std::string::npos) << entry.path();
}

// Six copies of one building, each turned, carry one texture turned with them: one word's
// patch rebuilds every copy. Laid without its turn a copy's texture would be another (the
// pattern is not symmetric), so this fails if the rotation or the mirror is wrong.
TEST_F(ImageExport, OneWordRebuildsEveryTurnedCopyOfItsTexture) {
  const json image = image_export(path("copies-result.gpkg"), "ortho", path("copies.tif"), path("copies-rebuilt.tif"));
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image["words"], 1);
  EXPECT_EQ(image["rebuilt"]["instances"], 6);
  EXPECT_EQ(image["rebuilt"]["unfilled"], 0);
  std::ifstream csv(path("copies-rebuilt.csv"));
  std::string line;
  std::getline(csv, line);
  int rows = 0;
  while (std::getline(csv, line)) {
    ++rows;
    std::vector<std::string> fields;
    std::size_t from = 0;
    for (std::size_t at; (at = line.find(',', from)) != std::string::npos; from = at + 1) fields.push_back(line.substr(from, at - from));
    fields.push_back(line.substr(from));
    ASSERT_EQ(fields.size(), 5u) << line;
    EXPECT_GE(std::stod(fields[3]), 45.0) << line;
    EXPECT_GE(std::stod(fields[4]), 0.999) << line;
  }
  EXPECT_EQ(rows, 6);
  // Independently: the rebuilt pixels against the original's.
  std::int64_t pixels = 0;
  EXPECT_GE(independent_psnr(read_band(path("copies.tif")), read_band(path("copies-rebuilt.tif")), pixels), 45.0);
  EXPECT_GT(pixels, 6000);
}

// The figures are the imagery's, not the file's: the raster without its overviews gives the
// same to the digit (the rebuild reads full resolution), and warped into longitude/latitude
// (one more bilinear resampling, a pixel of 0.46 m east-west there) within 3 dB and 0.01 SSIM,
// over as many footprint pixels within 3 %.
TEST_F(ImageExport, AnotherCrsAndNoOverviewsGiveTheSameFigures) {
  const std::string raster = sample_data("atlanta.tif");
  const std::string plain = path("atlanta-no-overviews.tif"), geographic = path("atlanta-4326.tif");
  ASSERT_EQ(run_command("gdal_translate -q " + shell_quote(raster) + " " + shell_quote(plain)).exit_code, 0);
  ASSERT_EQ(run_command("gdalwarp -q -t_srs EPSG:4326 -r bilinear " + shell_quote(raster) + " " + shell_quote(geographic)).exit_code, 0);
  const json base = image_export(path("few.gpkg"), "ortho", raster, path("few.tif"));
  const json no_overviews = image_export(path("few.gpkg"), "ortho", plain, path("few-plain.tif"));
  const json lonlat = image_export(path("few.gpkg"), "ortho", geographic, path("few-4326.tif"));
  ASSERT_FALSE(base.empty() || no_overviews.empty() || lonlat.empty());
  EXPECT_EQ(base["words"], 2);
  EXPECT_EQ(no_overviews["rebuilt"], base["rebuilt"]);
  for (const auto* figure : {"psnr_db", "ssim"}) {
    const double a = base["rebuilt"][figure], b = lonlat["rebuilt"][figure];
    EXPECT_NEAR(a, b, std::string(figure) == "ssim" ? 0.01 : 3.0) << figure;
  }
  EXPECT_NEAR(lonlat["rebuilt"]["pixels"].get<double>(), base["rebuilt"]["pixels"].get<double>(), 0.03 * base["rebuilt"]["pixels"].get<double>());
  // Two words for 43 buildings: their atlas is a small share of the imagery they stand for.
  EXPECT_LT(base["bytes"]["atlas_share"].get<double>(), 0.2);
}

// The atlas: one GeoTIFF of the words' patches (a COG with DEFLATE) and a table of each
// patch's window and frame beside it; two exports, the same bytes.
TEST_F(ImageExport, TheAtlasIsACogAndATableTheSameEachTime) {
  const std::string raster = sample_data("atlanta.tif");
  const json image = image_export(path("few.gpkg"), "atlas", raster, path("atlas.tif"));
  ASSERT_FALSE(image.empty());
  const std::string first = digest(path("atlas.tif")), table = digest(path("atlas.csv"));
  image_export(path("few.gpkg"), "atlas", raster, path("atlas.tif"));
  EXPECT_EQ(digest(path("atlas.tif")), first);
  EXPECT_EQ(digest(path("atlas.csv")), table);
  const auto info = run_command("gdalinfo " + shell_quote(path("atlas.tif")));
  EXPECT_NE(info.out.find("LAYOUT=COG"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("COMPRESSION=DEFLATE"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("Size is " + std::to_string(image["atlas"]["width"].get<int>()) + ", " + std::to_string(image["atlas"]["height"].get<int>())),
            std::string::npos);
  std::ifstream csv(path("atlas.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "word_id,column,row,width,height,pixel_m,origin_lon,origin_lat,left_m,top_m");
  int rows = 0;
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, 2);
  for (const auto& entry : fs::directory_iterator(*dir)) EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos) << entry.path();
  // The report holds to its schema.
  const auto r = run_command(cli("export -q --json --overwrite --result " + shell_quote(path("few.gpkg")) + " --format atlas --raster " + shell_quote(raster) +
                                 " -o " + shell_quote(path("atlas.tif"))));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ofstream(path("atlas-report.json")) << r.out;
  const auto v = run_command("/usr/bin/python3 -c \"import json,sys,jsonschema; jsonschema.validate(json.load(open(sys.argv[1])), json.load(open(sys.argv[2])))\" " +
                             shell_quote(path("atlas-report.json")) + " " + shell_quote(std::string(URBANDICT_SCHEMAS) + "/report.schema.json"));
  EXPECT_EQ(v.exit_code, 0) << v.err;
}

// report --raster: the planners' page shows the imagery rebuilt from the words, its figures as
// export ortho measures them and the four largest instances of another structure's word as the
// original, the rebuilt and their difference; the JSON report says the same and holds to its
// schema; the working files beside the page are gone.
TEST_F(ImageExport, TheReportShowsTheRebuiltImagery) {
  const std::string raster = sample_data("atlanta.tif"), page = path("few.html");
  const auto r = run_command(cli("report -q --json --overwrite --result " + shell_quote(path("few.gpkg")) + " --raster " + shell_quote(raster) +
                                 " --html " + shell_quote(page)));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json report = json::parse(r.out);
  const json ortho = image_export(path("few.gpkg"), "ortho", raster, path("few-for-report.tif"));
  const json& image = report["report"]["image"];
  EXPECT_EQ(image["psnr_db"], ortho["rebuilt"]["psnr_db"]);
  EXPECT_EQ(image["ssim"], ortho["rebuilt"]["ssim"]);
  EXPECT_EQ(image["atlas_bytes"], ortho["bytes"]["atlas"]);
  EXPECT_EQ(image["pictures"], 4);
  std::ifstream in(page);
  const std::string html((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(html.find("<h2>The imagery rebuilt from the words</h2>"), std::string::npos);
  std::size_t figures = 0, images = 0;
  for (std::size_t at = 0; (at = html.find("<figure class=\"rebuilt\">", at)) != std::string::npos; ++at) ++figures;
  for (std::size_t at = 0; (at = html.find("<img src=\"data:image/png;base64,", at)) != std::string::npos; ++at) ++images;
  EXPECT_EQ(figures, 4u);
  EXPECT_EQ(images, 12u);
  EXPECT_NE(html.find("from word 2 (structure 37)"), std::string::npos);
  std::ofstream(path("report.json")) << r.out;
  const auto v = run_command("/usr/bin/python3 -c \"import json,sys,jsonschema; jsonschema.validate(json.load(open(sys.argv[1])), json.load(open(sys.argv[2])))\" " +
                             shell_quote(path("report.json")) + " " + shell_quote(std::string(URBANDICT_SCHEMAS) + "/report.schema.json"));
  EXPECT_EQ(v.exit_code, 0) << v.err;
  for (const auto& entry : fs::directory_iterator(*dir)) EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos) << entry.path();
}

// What cannot be done is said, and nothing is written.
TEST_F(ImageExport, WithoutARasterOrWithJpegOfSixteenBitsItIsRefused) {
  const std::string result = shell_quote(path("few.gpkg")), out = path("refused.tif");
  const auto no_raster = run_command(cli("export -q --result " + result + " --format ortho -o " + shell_quote(out)));
  EXPECT_EQ(no_raster.exit_code, 2);
  EXPECT_NE(no_raster.err.find("parameters.raster: format ortho needs the orthophoto"), std::string::npos) << no_raster.err;
  const auto jpeg = run_command(cli("export -q --result " + result + " --format atlas --compression jpeg --raster " + shell_quote(sample_data("atlanta.tif")) +
                                    " -o " + shell_quote(out)));
  EXPECT_EQ(jpeg.exit_code, 2);
  EXPECT_NE(jpeg.err.find("JPEG holds 8-bit images of 1 or 3 bands; this raster has 1 band(s) of UInt16"), std::string::npos) << jpeg.err;
  const auto extension = run_command(cli("export -q --result " + result + " --format atlas --raster " + shell_quote(sample_data("atlanta.tif")) + " -o " +
                                         shell_quote(path("refused.png"))));
  EXPECT_EQ(extension.exit_code, 2);
  EXPECT_NE(extension.err.find("does not end in .tif or .tiff"), std::string::npos) << extension.err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(path("refused.csv")));
}

}  // namespace
