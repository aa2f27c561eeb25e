#include "run/steps.hpp"

#include <algorithm>
#include <map>

#include <GeographicLib/Config.h>
#include <gdal.h>
#include <geos_c.h>
#include <proj.h>
#include <sqlite3.h>

#include "core/error.hpp"
#include "core/log.hpp"
#include "core/utf8.hpp"
#include "core/version.hpp"

namespace urbandict::run {
namespace {

using nlohmann::json;

json crs_json(const io::crs_description& c) {
  return {{"name", c.name},
          {"authority", c.authority.empty() ? json(nullptr) : json(c.authority)},
          {"kind", c.kind},
          {"linear_unit", c.linear_unit.empty() ? json(nullptr) : json(c.linear_unit)},
          {"unit_to_metre", c.unit_to_metre ? json(*c.unit_to_metre) : json(nullptr)},
          {"assumed", c.assumed}};
}

json optional_json(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

// Raster facts and how many structures it covers (centroid on a valid pixel).
json raster_json(const io::raster_source& raster, const geom::metric_frame& frame, const geom::assembly& built, json& warnings) {
  const io::raster_info& info = raster.info();
  json overviews = json::array();
  for (const auto& o : info.overviews) overviews.push_back({{"width", o.width}, {"height", o.height}, {"pixel_size_m", optional_json(o.pixel_size_m)}});
  json coverage = {{"structures", built.structures.size()}, {"covered", 0}, {"fraction", nullptr}};
  std::vector<double> x, y;
  for (const auto& s : built.structures) {
    x.push_back(s.origin_lonlat.x);
    y.push_back(s.origin_lonlat.y);
  }
  if (!frame.lonlat_to(info.crs.wkt, x, y)) {
    coverage["note"] = "the raster's CRS '" + info.crs.name + "' cannot be related to the vector CRS, so no structure can be sampled";
    log::warn(warnings, coverage["note"].get<std::string>());
  } else {
    const auto values = raster.sample(x, y, 1, 0);
    const auto covered = std::count_if(values.begin(), values.end(), [](const auto& v) { return v.has_value(); });
    coverage["covered"] = covered;
    if (!values.empty()) coverage["fraction"] = static_cast<double>(covered) / static_cast<double>(values.size());
  }
  return {{"path", info.path}, {"driver", info.driver}, {"crs", crs_json(info.crs)}, {"width", info.width}, {"height", info.height},
          {"bands", info.bands}, {"band_types", info.band_types}, {"pixel_size", {info.geotransform[1], info.geotransform[5]}},
          {"pixel_size_m", optional_json(info.pixel_size_m)}, {"nodata", optional_json(info.nodata)}, {"overviews", overviews},
          {"files", files_json(info.files)}, {"coverage", coverage}};
}

// PROJ's proj_info() rewrites a static buffer on every call, so two runs in two threads would
// race on it (ThreadSanitizer saw it): read it once per process.
const std::string& proj_version() {
  static const std::string version = proj_info().version;
  return version;
}

// What reading a layer found, told to the host's log as soon as it is read: a run that fails
// later (the next input missing) has still said it.
void after_reading(const io::vector_layer& layer, json& warnings) {
  log::emit(log::level::notice, layer.role + ": read " + std::to_string(layer.features.size()) + " features of layer '" +
                                    layer.layer + "' of '" + layer.path + "'");
  if (layer.curved_or_3d_flattened) log::warn(warnings, layer.role + ": curved, Z or M geometries were linearised and flattened to 2D");
  if (layer.shapefile_without_dbf)
    log::warn(warnings, layer.role + ": '" + layer.path + "' has no .dbf beside it: its features are read without attributes");
  if (!layer.crs_note.empty()) log::warn(warnings, layer.crs_note);
}

// The run stops when no feature of the frame layer makes a structure, inspect included, so the
// message itself says why each was refused.
[[noreturn]] void throw_none_usable(const io::vector_layer& frame_layer, const std::string& frame_what, const geom::assembly& built) {
  if (frame_layer.features.empty()) throw error(status::input_invalid, frame_what + " has no features");
  std::map<std::string, std::int64_t> reasons;
  for (const auto& r : built.rejected)
    if (r.source == frame_layer.role) ++reasons[r.reason];
  std::string why;
  for (const auto& [reason, n] : reasons) why += (why.empty() ? "" : ", ") + reason + " " + std::to_string(n);
  const auto first = std::find_if(built.rejected.begin(), built.rejected.end(), [&](const auto& r) { return r.source == frame_layer.role; });
  if (first != built.rejected.end()) why += "; the first, fid " + std::to_string(first->fid) + ": " + first->detail;
  throw error(status::input_invalid, frame_what + ": none of its " + std::to_string(frame_layer.features.size()) +
                                         " features is a usable polygon (" + why + ")");
}

}  // namespace

json stats_json(std::vector<double> values) {
  if (values.empty()) return json::object();
  std::sort(values.begin(), values.end());
  double total = 0;
  for (double v : values) total += v;
  const std::size_t n = values.size();
  const double median = n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
  return {{"min", values.front()}, {"median", median}, {"mean", total / static_cast<double>(n)}, {"max", values.back()}, {"total", total}};
}

json vector_input_json(const io::vector_layer& layer, std::int64_t accepted, std::int64_t repaired,
                       const std::vector<geom::rejected_feature>& rejected) {
  const auto count = std::count_if(rejected.begin(), rejected.end(), [&](const geom::rejected_feature& r) { return r.source == layer.role; });
  return {{"path", layer.path}, {"layer", layer.layer}, {"driver", layer.driver}, {"geometry_type", layer.geometry_type},
          {"crs", crs_json(layer.crs)}, {"features", layer.features.size()}, {"accepted", accepted}, {"rejected", count},
          {"repaired", repaired}, {"files", files_json(layer.files)}};
}

json files_json(const std::vector<io::file_fingerprint>& files) {
  json list = json::array();
  for (const auto& f : files) list.push_back({{"path", f.path}, {"bytes", f.bytes}, {"sha256", f.sha256}});
  return list;
}

std::array<std::string, 4> input_paths(const request::inputs& in) {
  return {in.parcels ? in.parcels->path : std::string(), in.buildings ? in.buildings->path : std::string(), in.raster, in.result};
}

json versions_json() {
  return {{"urbandict", version_string()}, {"gdal", GDALVersionInfo("RELEASE_NAME")}, {"proj", proj_version()},
          {"geos", GEOSversion()}, {"geographiclib", GEOGRAPHICLIB_VERSION_STRING}, {"sqlite", sqlite3_libversion()}};
}

std::string finished_report(json& report, const json& warnings, const io::gdal_error_capture& gdal_errors) {
  report["warnings"] = warnings;
  for (const auto& w : gdal_errors.warnings()) report["warnings"].push_back("GDAL: " + as_utf8(w));
  return report.dump(2);
}

std::string result_report(const context& c, json report) {
  report["urbandict_version"] = version_string();
  report["algorithm"] = c.request().algorithm;
  report["parameters"] = c.request().parameters;
  report["versions"] = versions_json();
  report["warnings"] = c.warnings;
  for (const auto& w : c.gdal_errors.warnings()) report["warnings"].push_back("GDAL: " + w);
  return report.dump(2);
}

assembled_inputs::assembled_inputs(context& c, double image_weight, const progress& progress) {
  read_inputs(c, progress);
  assemble(c, progress);
  describe_inputs(c, progress);
  describe_structures();
  if (raster && image_weight > 0) images.emplace(c.proj, *frame, frame_layer->crs.wkt, *raster, 0);
}

void assembled_inputs::read_inputs(context& c, const progress& progress) {
  const auto& in = c.request().inputs;
  const auto [read_from, read_to] = plan.span(build_stage::read);
  const double input_end = in.buildings && in.parcels ? read_from + 0.6 * (read_to - read_from) : read_to;
  if (in.parcels) {
    io::read_options options;
    options.assume_crs = in.assume_crs;
    parcels = io::read_vector_layer("parcels", *in.parcels, options, progress.sub(read_from, input_end));
    after_reading(*parcels, c.warnings);
  }
  if (in.buildings) {
    io::read_options options;
    options.assume_crs = in.assume_crs;
    options.numeric_field = !in.height_field.empty() ? in.height_field : in.floors_field;
    options.target = parcels ? &parcels->crs : nullptr;
    buildings = io::read_vector_layer("buildings", *in.buildings, options, progress.sub(in.parcels ? input_end : read_from, read_to));
    after_reading(*buildings, c.warnings);
  }
  early_timing["read_s"] = clock.lap();
}

void assembled_inputs::assemble(context& c, const progress& progress) {
  const auto& in = c.request().inputs;
  frame_layer = parcels ? &*parcels : &*buildings;
  plan.set_structures(frame_layer->features.size());
  frame_what = frame_layer->role + " layer '" + frame_layer->layer + "' of '" + frame_layer->path + "'";
  frame.emplace(c.proj, frame_layer->crs.wkt, frame_what);

  geom::assembly_options assembly_options;
  assembly_options.min_area_m2 = in.min_area_m2;
  assembly_options.building_share_min = in.building_share_min;
  assembly_options.height_per_unit = in.floors_field.empty() ? 1.0 : in.storey_height_m;
  built = geom::assemble(c.geos, *frame, parcels ? &*parcels : nullptr, buildings ? &*buildings : nullptr, assembly_options,
                         plan.of(progress, build_stage::assembly));
  early_timing["assembly_s"] = clock.lap();
  if (built.structures.empty()) throw_none_usable(*frame_layer, frame_what, built);
}

void assembled_inputs::describe_inputs(context& c, const progress& progress) {
  const auto& in = c.request().inputs;
  report["urbandict_version"] = version_string();
  report["algorithm"] = c.asked().algorithm;
  report["parameters"] = c.asked().parameters;
  report["versions"] = versions_json();
  report["inputs"] = json::object();
  if (parcels) report["inputs"]["parcels"] = vector_input_json(*parcels, built.parcels_accepted, built.parcels_repaired, built.rejected);
  if (buildings) {
    json b = vector_input_json(*buildings, built.buildings_accepted, built.buildings_repaired, built.rejected);
    b["on_no_parcel"] = built.buildings_on_no_parcel;
    if (!in.height_field.empty() || !in.floors_field.empty())
      b["height"] = {{"field", !in.height_field.empty() ? in.height_field : in.floors_field},
                     {"kind", !in.height_field.empty() ? "height" : "floors"},
                     {"with_value", built.heights_with_value}, {"missing", built.heights_missing}};
    report["inputs"]["buildings"] = b;
  }
  if (!in.raster.empty()) raster.emplace(in.raster);
  if (raster) {
    report["inputs"]["raster"] = raster_json(*raster, *frame, built, c.warnings);
    const auto& coverage = report["inputs"]["raster"]["coverage"];
    if (coverage["fraction"].is_number() && coverage["covered"].get<std::int64_t>() == 0)
      log::warn(c.warnings, "the raster covers none of the structures (no centroid falls on a valid pixel)");
  }
  if (c.prepared.cut) check_same_inputs(*c.prepared.cut, report["inputs"]);
  summarised = plan.span(build_stage::assembly).second;
  progress.report(summarised, "inputs summarised");
  // Nothing reads the features as read from here on: the structures hold their own geometry,
  // the rejected features a copy of theirs. At city scale the WKB is half a kilobyte a parcel,
  // freed before the signatures and the queue are made in its place.
  for (auto* layer : {parcels ? &*parcels : nullptr, buildings ? &*buildings : nullptr})
    if (layer != nullptr) std::vector<io::vector_feature>().swap(layer->features);
}

void structure_tally::add(const geom::structure& s) {
  areas.push_back(s.area_m2);
  joined += s.parcel_fids.size() > 1 ? 1 : 0;
  with_buildings += s.building_fids.empty() ? 0 : 1;
}

json structure_tally::section() const {
  return {{"count", areas.size()}, {"joined", joined}, {"with_buildings", with_buildings}, {"area_m2", stats_json(areas)}};
}

json rejected_json(const std::vector<geom::rejected_feature>& rejected) {
  json by_reason = json::object();
  json examples = json::array();
  for (const auto& r : rejected) {
    by_reason[r.reason] = by_reason.value(r.reason, 0) + 1;
    if (examples.size() < 20) examples.push_back({{"source", r.source}, {"fid", r.fid}, {"reason", r.reason}, {"detail", r.detail}});
  }
  return {{"count", rejected.size()}, {"by_reason", by_reason}, {"examples", examples}};
}

void assembled_inputs::describe_structures() {
  structure_tally tally;
  for (const auto& s : built.structures) tally.add(s);
  report["structures"] = tally.section();
  report["rejected"] = rejected_json(built.rejected);
}

}  // namespace urbandict::run
