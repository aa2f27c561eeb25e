#include "run/algorithms/cut.hpp"

#include "run/algorithms/build.hpp"

namespace urbandict::run::algorithms {

// The cut's own parameters made its plan; what runs is the build's request, with the cut's
// output, overwrite and report_html.
std::string run(const cut_params&, context& c, const progress& progress) {
  return build_results(c.request().parameters.get<build_params>(), c, progress);
}

}  // namespace urbandict::run::algorithms
