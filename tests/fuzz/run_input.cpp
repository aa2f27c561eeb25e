// Fuzz target: the whole `build`, through the C ABI, on a small GeoPackage made from the bytes.
//
// Bytes: [eps][flags] then records [kind][n] [n x (int16 x, int16 y)], little-endian, where
//   eps   = 0.05 + 5 * byte / 255 metres
//   flags bit 0 mirror, bit 1 max norm, bit 2 relative units, bits 3-4 angles 8/16/32/64,
//         bit 5 lambda 0.5, bit 6 no buildings layer (building records are then dropped)
//   kind  bit 0: a building (else a parcel); the other bits: the building's floors
//   n     = 3 + byte % 14 vertices, each (x, y) = base + 5 cm x (int16, int16) in EPSG:32628
//           around the Tenerife sample (scripts: tests/fuzz/make_seeds.py quantises real ones).
// At most 12 records. The ring is closed by repeating its first vertex; it may cross itself,
// repeat points or enclose nothing: that is for the engine to handle.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <stdlib.h>

#include <nlohmann/json.hpp>
#include <ogrsf_frmts.h>

#include "core/utf8.hpp"
#include "fuzz_targets.hpp"
#include "urbandict.h"

namespace urbandict::fuzz {
namespace {

constexpr double base_x = 358850, base_y = 3124100, step_m = 0.05;
constexpr std::size_t max_records = 12;

struct ring_record {
  bool building = false;
  int floors = 0;
  std::vector<std::pair<double, double>> points;
};

struct decoded {
  double eps = 1;
  unsigned flags = 0;
  std::vector<ring_record> records;
};

decoded decode(const std::uint8_t* data, std::size_t size) {
  decoded d;
  if (size < 2) return d;
  d.eps = 0.05 + 5.0 * data[0] / 255.0;
  d.flags = data[1];
  std::size_t i = 2;
  auto int16_at = [&](std::size_t at) { return static_cast<std::int16_t>(data[at] | (data[at + 1] << 8)); };
  while (i + 2 <= size && d.records.size() < max_records) {
    ring_record r;
    r.building = (data[i] & 1) != 0;
    r.floors = data[i] >> 1;
    const std::size_t n = 3 + data[i + 1] % 14;
    i += 2;
    for (std::size_t k = 0; k < n && i + 4 <= size; ++k, i += 4)
      r.points.emplace_back(base_x + step_m * int16_at(i), base_y + step_m * int16_at(i + 2));
    if (r.points.empty()) break;
    if ((d.flags & 64) != 0 && r.building) continue;
    d.records.push_back(std::move(r));
  }
  return d;
}

struct dataset_closer {
  void operator()(GDALDataset* ds) const { GDALClose(ds); }
};

void write_layer(GDALDataset& ds, const char* name, const std::vector<ring_record>& records, bool buildings) {
  OGRSpatialReference srs;
  srs.importFromEPSG(32628);
  srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  OGRLayer* layer = ds.CreateLayer(name, &srs, wkbPolygon, nullptr);
  require(layer != nullptr, std::string("cannot create the layer ") + name);
  if (buildings) {
    OGRFieldDefn floors("floors", OFTInteger);
    layer->CreateField(&floors);
  }
  for (const auto& r : records) {
    if (r.building != buildings) continue;
    auto ring = std::make_unique<OGRLinearRing>();
    for (const auto& [x, y] : r.points) ring->addPoint(x, y);
    ring->addPoint(r.points.front().first, r.points.front().second);
    auto polygon = std::make_unique<OGRPolygon>();
    polygon->addRingDirectly(ring.release());
    OGRFeature feature(layer->GetLayerDefn());
    feature.SetGeometryDirectly(polygon.release());
    if (buildings) feature.SetField("floors", r.floors);
    require(layer->CreateFeature(&feature) == OGRERR_NONE, std::string("cannot write a feature of ") + name);
  }
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::vector<std::string> names_in(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

struct scratch_directory {
  std::string path;
  scratch_directory() {
    const char* shm = std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : "/tmp";
    std::string pattern = std::string(shm) + "/urbandict-fuzz-XXXXXX";
    require(mkdtemp(pattern.data()) != nullptr, "mkdtemp failed");
    path = pattern;
  }
  ~scratch_directory() {
    std::error_code ignored;
    std::filesystem::remove_all(path, ignored);
  }
};

struct run_outcome {
  int status = UD_ERROR;
  std::string message;
  nlohmann::json report;
};

run_outcome run(const nlohmann::json& request) {
  ud_context* ctx = nullptr;
  require(ud_context_new(&ctx) == UD_OK, "ud_context_new failed");
  char* report = nullptr;
  run_outcome outcome;
  outcome.status = ud_run(ctx, request.dump().c_str(), nullptr, nullptr, &report);
  outcome.message = ud_errmsg(ctx);
  if (report != nullptr) {
    outcome.report = nlohmann::json::parse(report);
    ud_free(report);
  }
  ud_context_free(ctx);
  return outcome;
}

}  // namespace

void run_input(const std::uint8_t* data, std::size_t size) {
  const decoded d = decode(data, size);
  const bool any_parcel = std::any_of(d.records.begin(), d.records.end(), [](const ring_record& r) { return !r.building; });
  if (!any_parcel) return;  // `build` needs parcels; nothing of the engine to test
  const bool with_buildings = (d.flags & 64) == 0;

  scratch_directory dir;
  const std::string input = dir.path + "/city.gpkg";
  {
    std::unique_ptr<GDALDataset, dataset_closer> ds(
        GetGDALDriverManager()->GetDriverByName("GPKG")->Create(input.c_str(), 0, 0, 0, GDT_Unknown, nullptr));
    require(ds != nullptr, "cannot create " + input);
    write_layer(*ds, "parcels", d.records, false);
    if (with_buildings) write_layer(*ds, "buildings", d.records, true);
  }
  const std::string input_before = file_bytes(input);

  nlohmann::json parameters = {{"parcels", input}, {"parcels_layer", "parcels"}, {"eps", d.eps},
                               {"angles", 8 << ((d.flags >> 3) & 3)}, {"oversample", 4}, {"rings", 4},
                               {"mirror", (d.flags & 1) != 0}, {"error_norm", (d.flags & 2) != 0 ? "max" : "rms"},
                               {"error_units", (d.flags & 4) != 0 ? "relative" : "metres"},
                               {"lambda", (d.flags & 32) != 0 ? 0.5 : 0.0}, {"k", 8}};
  if (with_buildings) {
    parameters["buildings"] = input;
    parameters["buildings_layer"] = "buildings";
    parameters["floors_field"] = "floors";
  }
  // Twice to the same path (the request, output path included, is recorded in the output):
  // the same bytes both times.
  parameters["output"] = dir.path + "/dictionary.gpkg";
  std::vector<std::string> outputs;
  for (int attempt = 0; attempt < 2; ++attempt) {
    const run_outcome outcome = run({{"algorithm", "build"}, {"parameters", parameters}});
    require(file_bytes(input) == input_before, "the input GeoPackage was modified");
    if (outcome.status != UD_OK) {
      // No usable polygon among the parcels is the one refusal these inputs may meet.
      require(outcome.status == UD_INPUT_INVALID, "status " + std::to_string(outcome.status) + ": " + outcome.message);
      require(is_utf8(outcome.message) && !outcome.message.empty(), "a bad error message: " + outcome.message);
      require(names_in(dir.path) == std::vector<std::string>{"city.gpkg"}, "a failed run left files behind");
      return;
    }
    require(outcome.report["structures"]["count"].get<std::int64_t>() >= 1, "a build without structures succeeded");
    require(names_in(dir.path) == std::vector<std::string>{"city.gpkg", "dictionary.gpkg"}, "the run left other files than its output");
    outputs.push_back(file_bytes(parameters["output"]));
    std::filesystem::remove(parameters["output"].get<std::string>());
  }
  require(outputs[0] == outputs[1], "the same input gave two different outputs");
}

}  // namespace urbandict::fuzz
