// The whole-run fuzz targets' shared parts (run_support.hpp).
#include "run_support.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <stdlib.h>

#include <ogrsf_frmts.h>

#include "fuzz_targets.hpp"
#include "urbandict.h"

namespace urbandict::fuzz {
namespace {

constexpr double base_x = 358850, base_y = 3124100, step_m = 0.05;
constexpr std::size_t max_records = 12;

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

}  // namespace

bool decoded_city::any_parcel() const {
  return std::any_of(records.begin(), records.end(), [](const ring_record& r) { return !r.building; });
}

decoded_city decode_city(const std::uint8_t* data, std::size_t size) {
  decoded_city d;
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
    if (!d.with_buildings() && r.building) continue;
    d.records.push_back(std::move(r));
  }
  return d;
}

void write_city(const decoded_city& city, const std::string& path) {
  std::unique_ptr<GDALDataset, dataset_closer> ds(GetGDALDriverManager()->GetDriverByName("GPKG")->Create(path.c_str(), 0, 0, 0, GDT_Unknown, nullptr));
  require(ds != nullptr, "cannot create " + path);
  write_layer(*ds, "parcels", city.records, false);
  if (city.with_buildings()) write_layer(*ds, "buildings", city.records, true);
}

nlohmann::json build_parameters(const decoded_city& city, const std::string& parcels) {
  nlohmann::json parameters = {{"parcels", parcels}, {"parcels_layer", "parcels"}, {"eps", city.eps},
                               {"angles", 8 << ((city.flags >> 3) & 3)}, {"oversample", 4}, {"rings", 4},
                               {"mirror", (city.flags & 1) != 0}, {"error_norm", (city.flags & 2) != 0 ? "max" : "rms"},
                               {"error_units", (city.flags & 4) != 0 ? "relative" : "metres"},
                               {"lambda", (city.flags & 32) != 0 ? 0.5 : 0.0}, {"k", 8}};
  if (city.with_buildings()) {
    parameters["buildings"] = parcels;
    parameters["buildings_layer"] = "buildings";
    parameters["floors_field"] = "floors";
  }
  return parameters;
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

scratch_directory::scratch_directory() {
  const char* shm = std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : "/tmp";
  std::string pattern = std::string(shm) + "/urbandict-fuzz-XXXXXX";
  require(mkdtemp(pattern.data()) != nullptr, "mkdtemp failed");
  path = pattern;
}

scratch_directory::~scratch_directory() {
  std::error_code ignored;
  std::filesystem::remove_all(path, ignored);
}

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

}  // namespace urbandict::fuzz
