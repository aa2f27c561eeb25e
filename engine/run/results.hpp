#pragma once
// The results a run writes (build, cut, synthesize): their targets, named before the work, and
// the one loop that stages each GeoPackage with the layers every result has (rejected, run),
// writes their HTML reports and publishes them all together.
#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/progress.hpp"
#include "io/file_output.hpp"
#include "io/layer_writer.hpp"
#include "run/context.hpp"
#include "run/steps.hpp"

namespace urbandict::run {

// The results of a request: one per value of `listed` (build's eps given as a list), each
// output and report named by its value, else the one asked for. `recorded` is the request's
// parameters as validated, `listed_name` the parameter `listed` holds.
std::vector<eps_result> eps_results(const nlohmann::json& recorded, const std::string& output, const std::string& html,
                                    const char* listed_name, const std::vector<double>* listed);

// What an algorithm that writes results adds to each of them.
class result_writer {
public:
  virtual ~result_writer() = default;
  // Once, before the first result, when every input file is known.
  virtual void prepare(nlohmann::json& report) = 0;
  // Result k's span of the run's progress, of n results.
  virtual std::pair<double, double> span(std::size_t k, std::size_t n) const = 0;
  // Writes result k's own layers to `output`, appending {name, features} to `layers`, and its
  // own sections to `one`, its report.
  virtual void write(std::size_t k, const eps_result& result, nlohmann::json& one, io::output_dataset& output, nlohmann::json& layers,
                     const progress& progress) = 0;
  // Writes the HTML report of a result (its report `one`), complete, to be published with it;
  // returns the report's "report" section.
  virtual nlohmann::json html(const nlohmann::json& one, const eps_result& result, io::publication& published) = 0;
};

// Writes every result of the prepared run through `writer`, publishes them together (or none),
// and returns the report's text.
std::string write_results(context& c, assembled_inputs& a, result_writer& writer, const progress& progress);

// What write_results takes of the inputs: the report so far (its inputs, structures and
// rejected sections), the layers' CRS, and the rejected features (read once the results are
// written: a partitioned build finds them as it goes).
struct result_inputs {
  nlohmann::json& report;
  const std::string& crs_wkt;
  const std::vector<geom::rejected_feature>& rejected;
};
std::string write_results(context& c, const result_inputs& in, result_writer& writer, const progress& progress);

}  // namespace urbandict::run
