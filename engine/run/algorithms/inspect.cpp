#include "run/algorithms/inspect.hpp"

#include "run/steps.hpp"

namespace urbandict::run::algorithms {

std::string run(const inspect_params&, context& c, const progress& progress) {
  assembled_inputs a(c, 0.0, progress);  // inspect has no image term
  progress.report(1.0, "done");
  return finished_report(a.report, c.warnings, c.gdal_errors);
}

}  // namespace urbandict::run::algorithms
