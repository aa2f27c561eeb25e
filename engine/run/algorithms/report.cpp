#include "run/algorithms/report.hpp"

#include "run/report_run.hpp"
#include "run/steps.hpp"

namespace urbandict::run::algorithms {

std::string run(const report_params& parameters, context& c, const progress& progress) {
  auto report = result_report(c, report_algorithm(parameters, progress));
  progress.report(1.0, "done");
  return report;
}

}  // namespace urbandict::run::algorithms
