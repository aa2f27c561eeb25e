#include "run/algorithms/synthesize.hpp"

#include "io/fingerprint.hpp"
#include "run/report_run.hpp"
#include "run/results.hpp"
#include "run/steps.hpp"
#include "run/synthesize_run.hpp"

namespace urbandict::run::algorithms {
namespace {

using nlohmann::json;

// The synthetic city's layers and the report's "synthesis" section, in the style prepare() read.
class synthesis_writer final : public result_writer {
public:
  synthesis_writer(const synthesize_params& parameters, context& c, assembled_inputs& a) : m_parameters(parameters), m_context(c), m_inputs(a) {}

  void prepare(json&) override {}

  std::pair<double, double> span(std::size_t, std::size_t) const override { return {m_inputs.summarised, 0.98}; }

  void write(std::size_t, const eps_result&, json& one, io::output_dataset& output, json& layers, const progress& progress) override {
    one["synthesis"] = synthesize_city(m_parameters, *m_context.prepared.dictionary_style, m_inputs.built, m_context.geos, m_context.proj,
                                       *m_inputs.frame, output, layers, m_context.warnings, progress);
  }

  json html(const json& one, const eps_result& result, io::publication& published) override {
    return write_synthesis_html(one["synthesis"], result.output, result.html, published);
  }

private:
  const synthesize_params& m_parameters;
  context& m_context;
  assembled_inputs& m_inputs;
};

}  // namespace

std::string run(const synthesize_params& parameters, context& c, const progress& progress) {
  assembled_inputs a(c, 0.0, progress);  // synthesis has no image term
  a.report["inputs"]["result"] = {{"path", parameters.result}, {"files", files_json({io::fingerprint_file(parameters.result)})}};
  synthesis_writer writer(parameters, c, a);
  return write_results(c, a, writer, progress);
}

std::vector<eps_result> results(const synthesize_params& parameters, const request::run_request& request) {
  return eps_results(request.parameters, parameters.output, parameters.report_html.value_or(std::string()), "eps", nullptr);
}

}  // namespace urbandict::run::algorithms
