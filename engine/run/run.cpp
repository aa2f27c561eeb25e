#include "run/run.hpp"

#include <algorithm>
#include <charconv>
#include <map>
#include <memory>
#include <optional>

#include <GeographicLib/Config.h>
#include <gdal.h>
#include <geos_c.h>
#include <nlohmann/json.hpp>
#include <proj.h>
#include <sqlite3.h>

#include "core/error.hpp"
#include "core/log.hpp"
#include "core/utf8.hpp"
#include "core/stage_clock.hpp"
#include "core/version.hpp"
#include "geom/geos.hpp"
#include "geom/metric_frame.hpp"
#include "geom/structures.hpp"
#include "io/file_output.hpp"
#include "io/gdal_errors.hpp"
#include "io/input_paths.hpp"
#include "io/qgis_project.hpp"
#include "io/result_source.hpp"
#include "io/layer_writer.hpp"
#include "io/raster_source.hpp"
#include "io/thread_option.hpp"
#include "io/vector_source.hpp"
#include "request/request.hpp"
#include "run/build_progress.hpp"
#include "run/cut_run.hpp"
#include "run/dictionary_run.hpp"
#include "run/export_run.hpp"
#include "run/report_run.hpp"
#include "run/rows.hpp"
#include "run/similarity_run.hpp"
#include "run/synthesize_run.hpp"

namespace urbandict::run {
namespace {

// The parameters that name an input file, as the report's `inputs` and the run table name them.
constexpr const char* input_roles[] = {"parcels", "buildings", "raster", "result"};

using nlohmann::json;

json crs_json(const io::crs_description& c) {
  return {{"name", c.name},
          {"authority", c.authority.empty() ? json(nullptr) : json(c.authority)},
          {"kind", c.kind},
          {"linear_unit", c.linear_unit.empty() ? json(nullptr) : json(c.linear_unit)},
          {"unit_to_metre", c.unit_to_metre ? json(*c.unit_to_metre) : json(nullptr)},
          {"assumed", c.assumed}};
}

json files_json(const std::vector<io::file_fingerprint>& files) {
  json list = json::array();
  for (const auto& f : files) list.push_back({{"path", f.path}, {"bytes", f.bytes}, {"sha256", f.sha256}});
  return list;
}

json optional_json(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

json stats_json(std::vector<double> values) {
  if (values.empty()) return json::object();
  std::sort(values.begin(), values.end());
  double total = 0;
  for (double v : values) total += v;
  const std::size_t n = values.size();
  const double median = n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
  return {{"min", values.front()}, {"median", median}, {"mean", total / static_cast<double>(n)}, {"max", values.back()}, {"total", total}};
}

struct inputs_read {
  std::optional<io::vector_layer> parcels;
  std::optional<io::vector_layer> buildings;
};

json vector_input_json(const io::vector_layer& layer, std::int64_t accepted, std::int64_t repaired,
                       const std::vector<geom::rejected_feature>& rejected) {
  const auto count = std::count_if(rejected.begin(), rejected.end(), [&](const geom::rejected_feature& r) { return r.source == layer.role; });
  return {{"path", layer.path}, {"layer", layer.layer}, {"driver", layer.driver}, {"geometry_type", layer.geometry_type},
          {"crs", crs_json(layer.crs)}, {"features", layer.features.size()}, {"accepted", accepted}, {"rejected", count},
          {"repaired", repaired}, {"files", files_json(layer.files)}};
}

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

std::vector<io::output_row> structure_rows(const geom::geos_context& geos, const geom::assembly& built) {
  std::vector<io::output_row> rows;
  rows.reserve(built.structures.size());
  for (const auto& s : built.structures) {
    rows.push_back({{s.id, s.source, s.source_fid, joined(s.parcel_fids), joined(s.building_fids),
                     static_cast<std::int64_t>(s.building_fids.size()), s.area_m2, s.perimeter_m, s.building_area_m2,
                     optional_field(s.height_m), optional_field(s.max_height_m), optional_field(s.scale_factor)},
                    geom::to_wkb(geos, s.geometry.get())});
  }
  return rows;
}

std::vector<io::output_row> rejected_rows(const geom::assembly& built) {
  std::vector<io::output_row> rows;
  for (const auto& r : built.rejected) rows.push_back({{r.source, r.fid, r.reason, r.detail, r.source == "parcels" ? io::field_value(r.fid) : io::field_value(std::monostate{})}, r.wkb});
  return rows;
}

std::vector<io::output_row> run_rows(const request::run_request& request, const json& report) {
  std::vector<io::output_row> rows;
  auto add = [&](const std::string& key, const std::string& value) { rows.push_back({{key, value}, {}}); };
  add("request", json({{"algorithm", request.algorithm}, {"parameters", request.parameters}}).dump());
  for (const auto& [name, version] : report["versions"].items()) add("version." + name, version.get<std::string>());
  for (const char* role : input_roles) {
    if (!report["inputs"].contains(role)) continue;
    const auto& input = report["inputs"][role];
    add(std::string("input.") + role + ".path", input["path"]);
    // Both forms, so that a cut finds the input after the result moved with its inputs, or alone.
    const io::recorded_input_path recorded = io::record_input_path(input["path"], report["output"]["path"]);
    add(std::string("input.") + role + ".absolute", recorded.absolute);
    if (recorded.relative) add(std::string("input.") + role + ".relative", *recorded.relative);
    if (input.contains("layer")) add(std::string("input.") + role + ".layer", input["layer"]);
    add(std::string("input.") + role + ".files", input["files"].dump());
  }
  add("count.structures", std::to_string(report["structures"]["count"].get<std::int64_t>()));
  add("count.rejected", std::to_string(report["rejected"]["count"].get<std::int64_t>()));
  for (const auto& [reason, n] : report["rejected"]["by_reason"].items()) add("count.rejected." + reason, std::to_string(n.get<std::int64_t>()));
  if (report.contains("dictionary")) {
    // The metrics, flattened: metric.words, metric.error.max, metric.iou.area_weighted_mean, ...
    // Timings and comparison counts are left out: they vary from run to run, and the same
    // request must write the same bytes.
    json metrics = report["dictionary"];
    metrics.erase("timing");
    metrics.erase("queue");
    const json flat = metrics.flatten();
    for (const auto& [pointer, value] : flat.items()) {
      std::string key = pointer.substr(1);
      std::replace(key.begin(), key.end(), '/', '.');
      add("metric." + key, value.is_string() ? value.get<std::string>() : value.dump());
    }
  }
  if (report.contains("synthesis")) {
    const json flat = report["synthesis"].flatten();
    for (const auto& [pointer, value] : flat.items()) {
      std::string key = pointer.substr(1);
      std::replace(key.begin(), key.end(), '/', '.');
      add("synthesis." + key, value.is_string() ? value.get<std::string>() : value.dump());
    }
  }
  return rows;
}

// PROJ's proj_info() rewrites a static buffer on every call, so two runs in two threads would
// race on it (ThreadSanitizer saw it): read it once per process.
const std::string& proj_version() {
  static const std::string version = proj_info().version;
  return version;
}

json versions_json() {
  return {{"urbandict", version_string()}, {"gdal", GDALVersionInfo("RELEASE_NAME")}, {"proj", proj_version()},
          {"geos", GEOSversion()}, {"geographiclib", GEOGRAPHICLIB_VERSION_STRING}, {"sqlite", sqlite3_libversion()}};
}

// One result a build writes: its parameters (eps one number), output and HTML report.
struct eps_result {
  json parameters;
  std::string output, html;
};

// A path with "_eps<value>" before its extension: city.gpkg at 0.5 is city_eps0.5.gpkg.
std::string with_eps(const std::string& path, double eps) {
  char shortest[32];
  const auto end = std::to_chars(shortest, shortest + sizeof shortest, eps).ptr;  // 0.5, 1, 2: the shortest that reads back
  const std::string tag = "_eps" + std::string(shortest, end);
  const std::size_t slash = path.find_last_of('/');
  const std::size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash) || dot == (slash == std::string::npos ? 0 : slash + 1))
    return path + tag;
  return path.substr(0, dot) + tag + path.substr(dot);
}

// build with eps a list: a result per eps, each named by it; anything else: the one asked for.
std::vector<eps_result> eps_results(const request::run_request& request, const std::string& report_html) {
  const json& eps = request.parameters.contains("eps") ? request.parameters["eps"] : json();
  if (!eps.is_array()) return {{request.parameters, request.output, report_html}};
  std::vector<eps_result> out;
  for (const auto& e : eps) {
    eps_result r{request.parameters, with_eps(request.output, e.get<double>()), report_html.empty() ? std::string() : with_eps(report_html, e.get<double>())};
    r.parameters["eps"] = e;
    r.parameters["output"] = r.output;
    if (!r.html.empty()) r.parameters["report_html"] = r.html;
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace

namespace {

// The report as the text a run returns, with its warnings and GDAL's. GDAL's messages may
// quote bytes of an input that are not UTF-8: those are replaced (U+FFFD), as JSON holds
// nothing else.
std::string finished_report(json& report, const json& warnings, const io::gdal_error_capture& gdal_errors) {
  report["warnings"] = warnings;
  for (const auto& w : gdal_errors.warnings()) report["warnings"].push_back("GDAL: " + as_utf8(w));
  return report.dump(2);
}

// What a run checks before it reads a feature, and all that check() does: the request, no
// input a special file and every input there, the output targets, synthesize's dictionary,
// the CRS given.
struct prepared_run {
  request::run_request asked;
  std::optional<cut_plan> cut;  // a cut goes through the build's pipeline, on the build's request
  std::vector<eps_result> results;
  // Every file the inputs are made of (GDAL's file lists, with their sidecars): no output may
  // be one of them.
  io::input_files inputs;
  std::optional<style> dictionary_style;
  bool writes = false;

  const request::run_request& request() const { return cut ? cut->build : asked; }
};

prepared_run prepare(const std::string& request_json) {
  prepared_run run{request::parse(request_json), std::nullopt, {}, {}, std::nullopt, false};
  const request::run_request& asked = run.asked;
  // Before anything opens an input: a FIFO or a device would block the run forever.
  for (const char* name : input_roles)
    if (asked.parameters.contains(name) && asked.parameters[name].is_string())
      io::check_not_special_file(asked.parameters[name].get<std::string>(), name);
  // A cut goes through the build's pipeline on the build's own inputs and parameters, with the
  // stored class tree cut in place of the neighbour search and the queue.
  if (asked.algorithm == "cut") run.cut = plan_cut(asked);
  const request::run_request& request = run.request();
  if (request.algorithm == "export" || request.algorithm == "report") return run;
  const auto& in = request.inputs;
  run.writes = request.algorithm == "build" || request.algorithm == "synthesize";
  run.results = eps_results(request, request.parameters.value("report_html", std::string()));
  if (run.writes) {
    // Fail at once on a target that cannot be written, not after the whole computation; the
    // files of each source are checked again when the output is created.
    io::input_files& inputs = run.inputs;
    for (const auto& source : {in.parcels, in.buildings})
      if (source) inputs.add_dataset(source->path);
    inputs.add_dataset(in.raster);
    if (run.cut) inputs.add_dataset(run.cut->source.path);
    if (request.parameters.contains("result")) inputs.add_dataset(request.parameters["result"]);
    // Nor may one output be another, or one of its journals.
    io::input_files output_files;
    for (const auto& r : run.results) {
      io::check_output_target(r.output, request.overwrite, inputs);
      if (!output_files.clash(r.output).empty()) throw error(status::output, "output '" + r.output + "' would be another output of this run");
      output_files.add_file(r.output);
    }
    for (const auto& r : run.results)
      if (!r.html.empty()) {
        io::check_file_target(r.html, request.overwrite, inputs);
        if (const std::string clash = output_files.clash(r.html); !clash.empty())
          throw error(status::output, "output '" + r.html + "' (the HTML report) would be the output GeoPackage '" + clash + "' or one of its journals");
        output_files.add_file(r.html);
      }
  }
  // synthesize: the dictionary and the parameters it was built with, read before any work.
  if (request.algorithm == "synthesize") run.dictionary_style = read_style(request.parameters);
  if (!in.assume_crs.empty()) io::check_crs_definition(in.assume_crs, "parameters.assume_crs");
  return run;
}

}  // namespace

void check(const std::string& request_json) {
  const io::gdal_error_capture gdal_errors;  // GDAL's messages stay off the host's stderr
  const prepared_run run = prepare(request_json);
  // A run finds a missing input when it comes to read it, after the targets are checked; so
  // does this, with the reader's words.
  for (const char* name : input_roles)
    if (run.asked.parameters.contains(name) && run.asked.parameters[name].is_string()) {
      const std::string path = run.asked.parameters[name].get<std::string>();
      const bool vector = std::string(name) == "parcels" || std::string(name) == "buildings";
      io::check_input_exists(path, std::string(name) + (vector ? " source '" : " '") + path + "'");
    }
}

std::string execute(const std::string& request_json, const progress& progress) {
  io::gdal_error_capture gdal_errors;
  // GDAL's /vsigzip/ keeps an index of a gzipped input in a ".properties" file beside it: that
  // would be a file written beside an input, which a run never does.
  const io::thread_option no_gzip_properties("CPL_VSIL_GZIP_WRITE_PROPERTIES", "NO");
  prepared_run run = prepare(request_json);
  const request::run_request& asked = run.asked;
  const std::optional<cut_plan>& cut = run.cut;
  const request::run_request& request = run.request();
  const auto& in = request.inputs;
  geom::proj_context proj;
  geom::geos_context geos;
  json warnings = json::array();

  // The algorithms that read a result, not parcels and buildings: their report, with what
  // every report carries.
  auto result_report = [&](json report) {
    report["urbandict_version"] = version_string();
    report["algorithm"] = request.algorithm;
    report["parameters"] = request.parameters;
    report["versions"] = versions_json();
    report["warnings"] = warnings;
    for (const auto& w : gdal_errors.warnings()) report["warnings"].push_back("GDAL: " + w);
    return report.dump(2);
  };
  if (request.algorithm == "export") return result_report(export_result(request, progress));
  if (request.algorithm == "report") {
    auto report = result_report(report_algorithm(request.parameters, progress));
    progress.report(1.0, "done");
    return report;
  }
  const bool writes = run.writes;
  const std::vector<eps_result>& results = run.results;
  io::input_files& inputs = run.inputs;
  const std::optional<style>& dictionary_style = run.dictionary_style;

  // Stage seconds before the dictionary's own, for the report's dictionary.timing (never
  // written to the output: they vary).
  stage_clock clock;
  json early_timing = json::object();
  auto lap = [&](const char* stage) { early_timing[stage] = clock.lap(); };
  inputs_read read;
  // What reading a layer found, told to the host's log as soon as it is read: a run that fails
  // later (the next input missing) has still said it.
  auto after_reading = [&](const io::vector_layer& layer) {
    log::emit(log::level::notice, layer.role + ": read " + std::to_string(layer.features.size()) + " features of layer '" +
                                      layer.layer + "' of '" + layer.path + "'");
    if (layer.curved_or_3d_flattened) log::warn(warnings, layer.role + ": curved, Z or M geometries were linearised and flattened to 2D");
    if (layer.shapefile_without_dbf)
      log::warn(warnings, layer.role + ": '" + layer.path + "' has no .dbf beside it: its features are read without attributes");
    if (!layer.crs_note.empty()) log::warn(warnings, layer.crs_note);
  };
  build_progress_plan plan;
  const auto [read_from, read_to] = plan.span(build_stage::read);
  const double input_end = in.buildings && in.parcels ? read_from + 0.6 * (read_to - read_from) : read_to;
  if (in.parcels) {
    io::read_options options;
    options.assume_crs = in.assume_crs;
    read.parcels = io::read_vector_layer("parcels", *in.parcels, options, progress.sub(read_from, input_end));
    after_reading(*read.parcels);
  }
  if (in.buildings) {
    io::read_options options;
    options.assume_crs = in.assume_crs;
    options.numeric_field = !in.height_field.empty() ? in.height_field : in.floors_field;
    options.target = read.parcels ? &read.parcels->crs : nullptr;
    read.buildings = io::read_vector_layer("buildings", *in.buildings, options, progress.sub(in.parcels ? input_end : read_from, read_to));
    after_reading(*read.buildings);
  }
  lap("read_s");
  const io::vector_layer& frame_layer = read.parcels ? *read.parcels : *read.buildings;
  plan.set_structures(frame_layer.features.size());
  const std::string frame_what = frame_layer.role + " layer '" + frame_layer.layer + "' of '" + frame_layer.path + "'";
  const geom::metric_frame frame(proj, (read.parcels ? read.parcels->crs : read.buildings->crs).wkt, frame_what);

  geom::assembly_options assembly_options;
  assembly_options.min_area_m2 = in.min_area_m2;
  assembly_options.building_share_min = in.building_share_min;
  assembly_options.height_per_unit = in.floors_field.empty() ? 1.0 : in.storey_height_m;
  const geom::assembly built = geom::assemble(geos, frame, read.parcels ? &*read.parcels : nullptr,
                                              read.buildings ? &*read.buildings : nullptr, assembly_options, plan.of(progress, build_stage::assembly));
  lap("assembly_s");
  if (built.structures.empty()) {
    if (frame_layer.features.empty()) throw error(status::input_invalid, frame_what + " has no features");
    // The run stops here, inspect included, so the message itself says why each was refused.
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

  json report;
  report["urbandict_version"] = version_string();
  report["algorithm"] = asked.algorithm;
  report["parameters"] = asked.parameters;
  report["versions"] = versions_json();
  report["inputs"] = json::object();
  if (read.parcels) report["inputs"]["parcels"] = vector_input_json(*read.parcels, built.parcels_accepted, built.parcels_repaired, built.rejected);
  if (read.buildings) {
    json b = vector_input_json(*read.buildings, built.buildings_accepted, built.buildings_repaired, built.rejected);
    b["on_no_parcel"] = built.buildings_on_no_parcel;
    if (!in.height_field.empty() || !in.floors_field.empty())
      b["height"] = {{"field", !in.height_field.empty() ? in.height_field : in.floors_field},
                     {"kind", !in.height_field.empty() ? "height" : "floors"},
                     {"with_value", built.heights_with_value}, {"missing", built.heights_missing}};
    report["inputs"]["buildings"] = b;
  }
  // The raster is opened once: for its report here, and for image signatures below.
  std::optional<io::raster_source> raster;
  if (!in.raster.empty()) raster.emplace(in.raster);
  if (raster) {
    report["inputs"]["raster"] = raster_json(*raster, frame, built, warnings);
    const auto& coverage = report["inputs"]["raster"]["coverage"];
    if (coverage["fraction"].is_number() && coverage["covered"].get<std::int64_t>() == 0)
      log::warn(warnings, "the raster covers none of the structures (no centroid falls on a valid pixel)");
  }
  if (cut) check_same_inputs(*cut, report["inputs"]);
  const double summarised = plan.span(build_stage::assembly).second;
  progress.report(summarised, "inputs summarised");
  // Nothing reads the features as read from here on: the structures hold their own geometry,
  // the rejected features a copy of theirs. At city scale the WKB is half a kilobyte a parcel,
  // freed before the signatures and the queue are made in its place.
  for (auto* layer : {read.parcels ? &*read.parcels : nullptr, read.buildings ? &*read.buildings : nullptr})
    if (layer != nullptr) std::vector<io::vector_feature>().swap(layer->features);

  std::vector<double> areas;
  std::int64_t joined_count = 0, with_buildings = 0;
  for (const auto& s : built.structures) {
    areas.push_back(s.area_m2);
    joined_count += s.parcel_fids.size() > 1 ? 1 : 0;
    with_buildings += s.building_fids.empty() ? 0 : 1;
  }
  report["structures"] = {{"count", built.structures.size()}, {"joined", joined_count}, {"with_buildings", with_buildings}, {"area_m2", stats_json(areas)}};
  json by_reason = json::object();
  json examples = json::array();
  for (const auto& r : built.rejected) {
    by_reason[r.reason] = by_reason.value(r.reason, 0) + 1;
    if (examples.size() < 20) examples.push_back({{"source", r.source}, {"fid", r.fid}, {"reason", r.reason}, {"detail", r.detail}});
  }
  report["rejected"] = {{"count", built.rejected.size()}, {"by_reason", by_reason}, {"examples", examples}};

  std::optional<similarity::image_sampler> images;
  if (raster && request.parameters.value("image_weight", 0.0) > 0) images.emplace(proj, frame, frame_layer.crs.wkt, *raster, 0);
  if (request.algorithm == "compare" || request.algorithm == "neighbours") {
    if (request.algorithm == "compare") {
      report["comparison"] = compare_section(request.parameters, built, images ? &*images : nullptr);
    } else {
      report["neighbours"] = neighbours_section(request.parameters, built, images ? &*images : nullptr, progress.sub(summarised, 0.99));
    }
  }

  if (writes) {
    if (request.algorithm == "synthesize") {
      const std::string result = request.parameters["result"];
      report["inputs"]["result"] = {{"path", result}, {"files", files_json({io::fingerprint_file(result)})}};
    }
    // The files each source was read from, as its reader listed them (the same as the check
    // before the work found, unless a file appeared meanwhile).
    for (const char* role : input_roles)
      if (report["inputs"].contains(role))
        for (const auto& f : report["inputs"][role]["files"]) inputs.add_file(f["path"]);
    std::optional<tree_cut> tree;
    if (cut) {
      tree = resolve_cut(*cut, built);
      report["cut"] = tree->report;
    }
    // What every eps shares: the signatures, sites, adjacency and frame turns.
    std::optional<dictionary_layer> layer;
    if (request.algorithm == "build") {
      layer.emplace(request.parameters, built, geos, frame, images ? &*images : nullptr, plan.of(progress, build_stage::layer));
      early_timing.update(layer->timing);
    }
    // Each result is staged, and all are published together once all are complete.
    std::vector<std::unique_ptr<io::output_dataset>> outputs;
    json per_eps = json::array();
    const json shared_report = report;
    for (std::size_t k = 0; k < results.size(); ++k) {
      const eps_result& r = results[k];
      const auto [from, to] = request.algorithm == "build" ? plan.result_span(k, results.size()) : std::pair<double, double>{summarised, 0.98};
      json one = shared_report;
      one["parameters"] = results.size() > 1 ? r.parameters : asked.parameters;
      outputs.push_back(std::make_unique<io::output_dataset>(r.output, request.overwrite, inputs, frame_layer.crs.wkt));
      io::output_dataset& output = *outputs.back();
      json layers = json::array();
      if (request.algorithm == "build") {
        if (k > 0) clock.lap();  // the time since is the last result's, not this one's
        // The rows are made again for each result rather than kept: at city scale their WKB is
        // half a kilobyte a structure, not to be held through the dictionary's search.
        layers.push_back({{"name", "structures"}, {"features", output.write_layer("structures", structure_rows(geos, built))}});
        progress.sub(from, to).report(plan.structures_end_within_result(), "wrote structures");
        early_timing["summary_and_structures_s"] = clock.lap();
        one["dictionary"] = build_dictionary(r.parameters, built, geos, frame, *layer, tree ? &*tree : nullptr, output, layers, plan,
                                             progress.sub(from, to));
        one["dictionary"]["timing"].update(early_timing);
      } else {
        one["synthesis"] = synthesize_city(request.parameters, *dictionary_style, built, geos, proj, frame, output, layers, warnings,
                                           progress.sub(from, to));
      }
      layers.push_back({{"name", "rejected"}, {"features", output.write_layer("rejected", rejected_rows(built))}});
      layers.push_back({{"name", "run"}, {"features", 0}});
      one["output"] = {{"path", r.output}, {"driver", output.driver()}, {"layers", layers}};
      // Which layer's field names which other's features, for a host that loads the layers
      // (the QGIS toolbox makes them project relations, as the project in the file has them).
      std::vector<std::string> names;
      for (const auto& l : layers) names.push_back(l["name"]);
      json relations = json::array();
      for (const auto& rel : io::layer_relations(names))
        relations.push_back({{"referencing", rel.referencing}, {"field", rel.field}, {"referenced", rel.referenced}});
      one["output"]["relations"] = relations;
      one["warnings"] = warnings;
      request::run_request recorded = asked;
      if (results.size() > 1) recorded.parameters = r.parameters;
      auto rows = run_rows(recorded, one);
      // A cut's dictionary still comes from its build: the request that a further cut reads.
      if (cut) rows.push_back({{std::string("build.request"), json({{"algorithm", "build"}, {"parameters", cut->source.build_parameters}}).dump()}, {}});
      one["output"]["layers"][layers.size() - 1]["features"] = rows.size();
      output.write_layer("run", rows);
      per_eps.push_back(std::move(one));
    }
    // The GeoPackages and their HTML reports are published together, once all are complete,
    // or none is: a report that cannot be written leaves no GeoPackage either.
    io::publication published(inputs, request.overwrite);
    for (auto& output : outputs) output->finish(published);
    // Read back from the complete file, so the report shows exactly what it holds.
    for (std::size_t k = 0; k < results.size(); ++k) {
      if (results[k].html.empty()) continue;
      if (request.algorithm == "synthesize") {
        per_eps[k]["report"] = write_synthesis_html(per_eps[k]["synthesis"], results[k].output, results[k].html, published);
        continue;
      }
      io::result_dataset written = io::read_result(published.temporary_of(results[k].output));
      written.path = results[k].output;
      per_eps[k]["report"] = write_html_report(written, results[k].html, published, urbandict::progress());
    }
    // The last progress call comes before the rename: a cancel there still leaves nothing,
    // and once the outputs are published no callback can ask to take them back.
    progress.report(1.0, "done");
    if (results.size() == 1) {
      report = std::move(per_eps[0]);
    } else {
      // Several eps: each result's own sections, in the order of the eps given.
      report["results"] = json::array();
      for (auto& one : per_eps) {
        json entry = {{"eps", one["parameters"]["eps"]}, {"output", one["output"]}, {"dictionary", one["dictionary"]}};
        if (one.contains("report")) entry["report"] = one["report"];
        report["results"].push_back(std::move(entry));
      }
    }
    // The report is complete text before anything is published: nothing that can still fail
    // (a name that is not UTF-8 reaching JSON) comes after the rename, so an error never
    // leaves an output behind.
    const std::string text = finished_report(report, warnings, gdal_errors);
    published.publish();
    return text;
  }
  progress.report(1.0, "done");
  return finished_report(report, warnings, gdal_errors);
}

}  // namespace urbandict::run
