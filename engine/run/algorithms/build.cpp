#include "run/algorithms/build.hpp"

#include "geom/geos.hpp"
#include "io/result_source.hpp"
#include "run/detail/dictionary_stages.hpp"
#include "run/dictionary_run.hpp"
#include "run/partitioned_build.hpp"
#include "run/report_run.hpp"
#include "run/results.hpp"
#include "run/rows.hpp"
#include "run/steps.hpp"

namespace urbandict::run::algorithms {
namespace {

using nlohmann::json;

// Each result: its structures layer, then its dictionary's layers, from what every eps shares
// (the signatures, sites, adjacency and frame turns) and, for a cut, the stored tree.
class dictionary_writer final : public result_writer {
public:
  // `whole` is the run's progress, which the shared layer's stage is a span of.
  dictionary_writer(const build_params& parameters, context& c, assembled_inputs& a, const progress& whole)
      : m_parameters(parameters), m_context(c), m_inputs(a), m_whole(whole) {}

  void prepare(json& report) override {
    if (m_context.prepared.cut) {
      m_tree = resolve_cut(*m_context.prepared.cut, m_inputs.built);
      report["cut"] = m_tree->report;
    }
    m_layer.emplace(m_parameters, m_inputs.built, m_context.geos, *m_inputs.frame, m_inputs.images ? &*m_inputs.images : nullptr,
                    m_inputs.plan.of(m_whole, build_stage::layer));
    m_inputs.early_timing.update(m_layer->timing);
    // Signatures and adjacency made, the structures' GEOS geometry is not read again.
    geom::stow_geometries(m_context.geos, m_inputs.built.structures);
  }

  std::pair<double, double> span(std::size_t k, std::size_t n) const override { return m_inputs.plan.result_span(k, n); }

  void write(std::size_t k, const eps_result& result, json& one, io::output_dataset& output, json& layers, const progress& progress) override {
    if (k > 0) m_inputs.clock.lap();  // the time since is the last result's, not this one's
    // The rows are made again for each result rather than kept: at city scale their WKB is
    // half a kilobyte a structure, not to be held through the dictionary's search.
    layers.push_back({{"name", "structures"}, {"features", output.write_layer("structures", detail::structure_rows(m_context.geos, m_inputs.built.structures))}});
    progress.report(m_inputs.plan.structures_end_within_result(), "wrote structures");
    m_inputs.early_timing["summary_and_structures_s"] = m_inputs.clock.lap();
    build_params at = m_parameters;
    if (result.eps) at.eps = {*result.eps};
    one["dictionary"] = build_dictionary(at, m_inputs.built, m_context.geos, *m_inputs.frame, *m_layer, m_tree ? &*m_tree : nullptr, output,
                                         layers, m_inputs.plan, progress);
    one["dictionary"]["timing"].update(m_inputs.early_timing);
  }

  json html(const json&, const eps_result& result, io::publication& published) override {
    io::result_dataset written = io::read_result(published.temporary_of(result.output));
    written.path = result.output;
    return write_html_report(written, result.html, published, urbandict::progress());
  }

private:
  const build_params& m_parameters;
  context& m_context;
  assembled_inputs& m_inputs;
  progress m_whole;
  std::optional<tree_cut> m_tree;
  std::optional<dictionary_layer> m_layer;
};

}  // namespace

std::string run(const build_params& parameters, context& c, const progress& progress) {
  if (const auto size = partition_size_for(parameters, c)) return partitioned_build(parameters, c, *size, progress);
  return build_results(parameters, c, progress);
}

std::vector<eps_result> results(const build_params& parameters, const request::run_request& request) {
  return eps_results(request.parameters, parameters.output, parameters.report_html.value_or(std::string()), "eps",
                     parameters.eps_listed ? &parameters.eps : nullptr);
}

std::string build_results(const build_params& parameters, context& c, const progress& progress) {
  assembled_inputs a(c, parameters.image_weight, progress);
  dictionary_writer writer(parameters, c, a, progress);
  return write_results(c, a, writer, progress);
}

}  // namespace urbandict::run::algorithms
