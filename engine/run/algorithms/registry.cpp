#include "run/algorithms/registry.hpp"

#include <array>

#include "core/error.hpp"
#include "run/algorithms/build.hpp"
#include "run/algorithms/compare.hpp"
#include "run/algorithms/cut.hpp"
#include "run/algorithms/export.hpp"
#include "run/algorithms/inspect.hpp"
#include "run/algorithms/neighbours.hpp"
#include "run/algorithms/report.hpp"
#include "run/algorithms/synthesize.hpp"

namespace urbandict::run::algorithms {
namespace {

// The request's own parameters (a cut's, not its build's), as the algorithm's struct.
template <class Params>
std::string run_typed(context& c, const progress& progress) {
  return run(c.asked().parameters.get<Params>(), c, progress);
}

template <class Params>
std::vector<eps_result> results_typed(const request::run_request& request) {
  return results(request.parameters.get<Params>(), request);
}

struct properties {
  bool reads_layers = false, writes_result = false, needs_cut_plan = false, needs_style = false;
};

template <class Params>
constexpr entry entry_of(properties p, std::vector<eps_result> (*writes)(const request::run_request&) = nullptr) {
  return {Params::id, Params::names, p.reads_layers, p.writes_result, p.needs_cut_plan, p.needs_style, writes, &run_typed<Params>};
}

// A cut's results are those of the build's request it runs on.
const std::array<entry, 8> registry = {
    entry_of<inspect_params>({.reads_layers = true}),
    entry_of<build_params>({.reads_layers = true, .writes_result = true}, &results_typed<build_params>),
    entry_of<cut_params>({.reads_layers = true, .writes_result = true, .needs_cut_plan = true}, &results_typed<build_params>),
    entry_of<compare_params>({.reads_layers = true}),
    entry_of<neighbours_params>({.reads_layers = true}),
    entry_of<export_params>({}),
    entry_of<report_params>({}),
    entry_of<synthesize_params>({.reads_layers = true, .writes_result = true, .needs_style = true}, &results_typed<synthesize_params>),
};

}  // namespace

std::span<const entry> entries() { return registry; }

const entry& find(std::string_view id) {
  for (const entry& e : registry)
    if (e.id == id) return e;
  throw error(status::internal, "algorithm '" + std::string(id) + "' is in the schema but has no entry in the registry");
}

}  // namespace urbandict::run::algorithms
