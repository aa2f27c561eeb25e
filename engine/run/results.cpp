#include "run/results.hpp"

#include <algorithm>
#include <charconv>
#include <memory>

#include "io/input_paths.hpp"
#include "io/qgis_project.hpp"
#include "io/result_source.hpp"
#include "run/rows.hpp"

namespace urbandict::run {
namespace {

using nlohmann::json;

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

std::vector<io::output_row> rejected_rows(const std::vector<geom::rejected_feature>& rejected) {
  std::vector<io::output_row> rows;
  io::row_builder row("rejected");
  for (const auto& r : rejected)
    rows.push_back(row.set("source", r.source)
                       .set("source_fid", r.fid)
                       .set("reason", r.reason)
                       .set("detail", r.detail)
                       .set("parcel_fid", r.source == "parcels" ? io::field_value(r.fid) : io::field_value(std::monostate{}))
                       .take(r.wkb));
  return rows;
}

// A report section flattened into rows: prefix.a.b for {"a": {"b": value}}.
void add_flattened(std::vector<io::output_row>& rows, const std::string& prefix, const json& section) {
  const json flat = section.flatten();
  for (const auto& [pointer, value] : flat.items()) {
    std::string key = pointer.substr(1);
    std::replace(key.begin(), key.end(), '/', '.');
    rows.push_back(run_row(prefix + key, value.is_string() ? value.get<std::string>() : value.dump()));
  }
}

std::vector<io::output_row> run_rows(const request::run_request& request, const json& report) {
  std::vector<io::output_row> rows;
  auto add = [&](const std::string& key, const std::string& value) { rows.push_back(run_row(key, value)); };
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
    add_flattened(rows, "metric.", metrics);
  }
  if (report.contains("synthesis")) add_flattened(rows, "synthesis.", report["synthesis"]);
  return rows;
}

// Which layer's field names which other's features, for a host that loads the layers (the QGIS
// toolbox makes them project relations, as the project in the file has them).
json relations_json(const json& layers) {
  std::vector<std::string> names;
  for (const auto& l : layers) names.push_back(l["name"]);
  json relations = json::array();
  for (const auto& rel : io::layer_relations(names))
    relations.push_back({{"referencing", rel.referencing}, {"field", rel.field}, {"referenced", rel.referenced}});
  return relations;
}

// Several eps: each result's own sections, in the order of the eps given.
json results_section(std::vector<json>& per_eps) {
  json list = json::array();
  for (auto& one : per_eps) {
    json entry = {{"eps", one["parameters"]["eps"]}, {"output", one["output"]}, {"dictionary", one["dictionary"]}};
    if (one.contains("report")) entry["report"] = one["report"];
    list.push_back(std::move(entry));
  }
  return list;
}

}  // namespace

std::vector<eps_result> eps_results(const json& recorded, const std::string& output, const std::string& html, const char* listed_name,
                                    const std::vector<double>* listed) {
  if (listed == nullptr) return {{recorded, output, html, std::nullopt}};
  std::vector<eps_result> out;
  for (std::size_t i = 0; i < listed->size(); ++i) {
    const double eps = (*listed)[i];
    eps_result r{recorded, with_eps(output, eps), html.empty() ? std::string() : with_eps(html, eps), eps};
    // The record keeps the value as the request wrote it (1, not 1.0): the run table holds the
    // request's own text.
    r.parameters[listed_name] = recorded[listed_name][i];
    r.parameters["output"] = r.output;
    if (!r.html.empty()) r.parameters["report_html"] = r.html;
    out.push_back(std::move(r));
  }
  return out;
}

std::string write_results(context& c, assembled_inputs& a, result_writer& writer, const progress& progress) {
  return write_results(c, result_inputs{a.report, a.frame_layer->crs.wkt, a.built.rejected}, writer, progress);
}

std::string write_results(context& c, const result_inputs& in, result_writer& writer, const progress& progress) {
  const request::run_request& asked = c.asked();
  const request::run_request& request = c.request();
  const std::vector<eps_result>& results = c.prepared.results;
  io::input_files& inputs = c.prepared.inputs;
  json& report = in.report;
  // The files each source was read from, as its reader listed them (the same as the check
  // before the work found, unless a file appeared meanwhile).
  for (const char* role : input_roles)
    if (report["inputs"].contains(role))
      for (const auto& f : report["inputs"][role]["files"]) inputs.add_file(f["path"]);
  writer.prepare(report);
  // Each result is staged, and all are published together once all are complete.
  std::vector<std::unique_ptr<io::output_dataset>> outputs;
  std::vector<json> per_eps;
  const json shared_report = report;
  for (std::size_t k = 0; k < results.size(); ++k) {
    const eps_result& r = results[k];
    const auto [from, to] = writer.span(k, results.size());
    json one = shared_report;
    one["parameters"] = results.size() > 1 ? r.parameters : asked.parameters;
    outputs.push_back(std::make_unique<io::output_dataset>(r.output, request.overwrite, inputs, in.crs_wkt));
    io::output_dataset& output = *outputs.back();
    json layers = json::array();
    writer.write(k, r, one, output, layers, progress.sub(from, to));
    layers.push_back({{"name", "rejected"}, {"features", output.write_layer("rejected", rejected_rows(in.rejected))}});
    layers.push_back({{"name", "run"}, {"features", 0}});
    one["output"] = {{"path", r.output}, {"driver", output.driver()}, {"layers", layers}};
    one["output"]["relations"] = relations_json(layers);
    one["warnings"] = c.warnings;
    request::run_request recorded = asked;
    if (results.size() > 1) recorded.parameters = r.parameters;
    auto rows = run_rows(recorded, one);
    // A cut's dictionary still comes from its build: the request that a further cut reads.
    if (c.prepared.cut)
      rows.push_back(run_row("build.request", json({{"algorithm", std::string(algorithms::build_params::id)}, {"parameters", c.prepared.cut->source.build_parameters}}).dump()));
    one["output"]["layers"][layers.size() - 1]["features"] = rows.size();
    output.write_layer("run", rows);
    per_eps.push_back(std::move(one));
  }
  // The GeoPackages and their HTML reports are published together, once all are complete,
  // or none is: a report that cannot be written leaves no GeoPackage either.
  io::publication published(inputs, request.overwrite);
  for (auto& output : outputs) output->finish(published);
  // Read back from the complete file, so the report shows exactly what it holds.
  for (std::size_t k = 0; k < results.size(); ++k)
    if (!results[k].html.empty()) per_eps[k]["report"] = writer.html(per_eps[k], results[k], published);
  // The last progress call comes before the rename: a cancel there still leaves nothing,
  // and once the outputs are published no callback can ask to take them back.
  progress.report(1.0, "done");
  if (results.size() == 1) report = std::move(per_eps[0]);
  else report["results"] = results_section(per_eps);
  // The report is complete text before anything is published: nothing that can still fail
  // (a name that is not UTF-8 reaching JSON) comes after the rename, so an error never
  // leaves an output behind.
  const std::string text = finished_report(report, c.warnings, c.gdal_errors);
  published.publish();
  return text;
}

}  // namespace urbandict::run
