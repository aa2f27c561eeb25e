#include "run/algorithms/export.hpp"

#include "run/export_run.hpp"
#include "run/steps.hpp"

namespace urbandict::run::algorithms {

std::string run(const export_params& parameters, context& c, const progress& progress) {
  return result_report(c, export_result(parameters, progress));
}

}  // namespace urbandict::run::algorithms
