#include "run/algorithms/compare.hpp"

#include "run/similarity_run.hpp"
#include "run/steps.hpp"

namespace urbandict::run::algorithms {

std::string run(const compare_params& parameters, context& c, const progress& progress) {
  assembled_inputs a(c, parameters.image_weight, progress);
  a.report["comparison"] = compare_section(parameters, a.built, a.images ? &*a.images : nullptr);
  progress.report(1.0, "done");
  return finished_report(a.report, c.warnings, c.gdal_errors);
}

}  // namespace urbandict::run::algorithms
