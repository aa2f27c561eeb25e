#include "run/run.hpp"

#include "core/error.hpp"
#include "io/file_output.hpp"
#include "io/gdal_errors.hpp"
#include "io/input_paths.hpp"
#include "io/thread_option.hpp"
#include "request/request.hpp"
#include "run/algorithms/parameters.hpp"
#include "run/algorithms/registry.hpp"
#include "run/context.hpp"
#include "run/steps.hpp"

namespace urbandict::run {
namespace {

// Fail at once on a target that cannot be written, not after the whole computation; the files
// of each source are checked again when the output is created.
void check_targets(prepared_run& run) {
  const request::run_request& request = run.request();
  io::input_files& inputs = run.inputs;
  const auto& in = request.inputs;
  for (const auto& source : {in.parcels, in.buildings})
    if (source) inputs.add_dataset(source->path);
  inputs.add_dataset(in.raster);
  if (run.cut) inputs.add_dataset(run.cut->source.path);
  if (!in.result.empty()) inputs.add_dataset(in.result);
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

prepared_run prepare(const std::string& request_json) {
  prepared_run run{request::parse(request_json), nullptr, std::nullopt, {}, {}, std::nullopt};
  run.algorithm = &algorithms::find(run.asked.algorithm);
  const algorithms::entry& algorithm = *run.algorithm;
  // Before anything opens an input: a FIFO or a device would block the run forever.
  const auto asked_paths = input_paths(run.asked.inputs);
  for (std::size_t i = 0; i < asked_paths.size(); ++i)
    if (!asked_paths[i].empty()) io::check_not_special_file(asked_paths[i], input_roles[i]);
  // A cut goes through the build's pipeline on the build's own inputs and parameters, with the
  // stored class tree cut in place of the neighbour search and the queue.
  if (algorithm.needs_cut_plan) run.cut = plan_cut(run.asked.parameters.get<algorithms::cut_params>());
  if (!algorithm.reads_layers) return run;
  const request::run_request& request = run.request();
  if (algorithm.writes_result) {
    run.results = algorithm.results(request);
    check_targets(run);
  }
  // synthesize: the dictionary and the parameters it was built with, read before any work.
  if (algorithm.needs_style) run.dictionary_style = read_style(request.parameters.get<algorithms::synthesize_params>());
  if (!request.inputs.assume_crs.empty()) io::check_crs_definition(request.inputs.assume_crs, "parameters.assume_crs");
  return run;
}

}  // namespace

void check(const std::string& request_json) {
  const io::gdal_error_capture gdal_errors;  // GDAL's messages stay off the host's stderr
  const prepared_run run = prepare(request_json);
  // A run finds a missing input when it comes to read it, after the targets are checked; so
  // does this, with the reader's words.
  const auto paths = input_paths(run.asked.inputs);
  for (std::size_t i = 0; i < paths.size(); ++i)
    if (!paths[i].empty()) {
      const std::string name = input_roles[i];
      const bool vector = name == "parcels" || name == "buildings";
      io::check_input_exists(paths[i], name + (vector ? " source '" : " '") + paths[i] + "'");
    }
}

std::string execute(const std::string& request_json, const progress& progress) {
  io::gdal_error_capture gdal_errors;
  // GDAL's /vsigzip/ keeps an index of a gzipped input in a ".properties" file beside it: that
  // would be a file written beside an input, which a run never does.
  const io::thread_option no_gzip_properties("CPL_VSIL_GZIP_WRITE_PROPERTIES", "NO");
  context c(prepare(request_json), gdal_errors);
  return c.prepared.algorithm->run(c, progress);
}

}  // namespace urbandict::run
