#pragma once
// What one run carries from its checks to its algorithm: the request (and, for a cut, the
// build's request it runs on), the results it will write, the files no output may be, the
// dictionary synthesize reads, and the run's libraries' contexts and warnings.
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "geom/geos.hpp"
#include "geom/metric_frame.hpp"
#include "io/file_output.hpp"
#include "io/gdal_errors.hpp"
#include "request/request.hpp"
#include "run/cut_run.hpp"
#include "run/synthesize_run.hpp"

namespace urbandict::run {

namespace algorithms {
struct entry;
}

// One result a run writes: its parameters as recorded (eps one number), output and HTML report.
struct eps_result {
  nlohmann::json parameters;
  std::string output, html;
  std::optional<double> eps;  // the one value of build's eps list this result is made at; none: the request's own
};

// What a run checks before it reads a feature, and all that check() does: the request, no
// input a special file and every input there, the output targets, synthesize's dictionary,
// the CRS given.
struct prepared_run {
  request::run_request asked;
  const algorithms::entry* algorithm = nullptr;  // the registry's entry for asked.algorithm
  std::optional<cut_plan> cut;  // a cut goes through the build's pipeline, on the build's request
  std::vector<eps_result> results;
  // Every file the inputs are made of (GDAL's file lists, with their sidecars): no output may
  // be one of them.
  io::input_files inputs;
  std::optional<style> dictionary_style;

  const request::run_request& request() const { return cut ? cut->build : asked; }
};

// A run under way: what prepare() checked, and what the algorithm's steps share.
struct context {
  context(prepared_run run, const io::gdal_error_capture& errors) : prepared(std::move(run)), gdal_errors(errors) {}
  context(const context&) = delete;
  context& operator=(const context&) = delete;

  prepared_run prepared;
  const io::gdal_error_capture& gdal_errors;  // GDAL's messages since the run began, for the report
  geom::proj_context proj;
  geom::geos_context geos;
  nlohmann::json warnings = nlohmann::json::array();

  const request::run_request& asked() const { return prepared.asked; }
  const request::run_request& request() const { return prepared.request(); }
};

}  // namespace urbandict::run
