// Fuzz target: the request JSON parser and validator (request::parse(), what ud_run() does before
// it opens anything), and the reading of validated values that the algorithms then do.
#include <cmath>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "core/utf8.hpp"
#include "fuzz_targets.hpp"
#include "request/request.hpp"
#include "run/algorithms/parameters.hpp"
#include "run/similarity_run.hpp"

namespace urbandict::fuzz {
namespace {

// The parameter declarations, as hosts receive them (ud_algorithms_json()).
const nlohmann::json& declared_parameters(const std::string& algorithm) {
  static const nlohmann::json description = request::algorithms_description();
  for (const auto& a : description["algorithms"])
    if (a["id"] == algorithm) return a["parameters"];
  throw broken_promise("parse() accepted the unknown algorithm '" + algorithm + "'");
}

// The parameters read into the algorithm's struct, as its run reads them, and the comparison
// options built from them where it has any.
template <class... Params>
void read_typed(const request::run_request& parsed) {
  const auto read = [&](auto tag) {
    using params = typename decltype(tag)::type;
    if (parsed.algorithm != params::id) return;
    const auto typed = parsed.parameters.get<params>();
    if constexpr (requires { typed.parcel_weight; }) (void)run::compare_options_from(typed);
  };
  (read(std::type_identity<Params>{}), ...);
}

// What the algorithms do with a validated request: integers read as integers, numbers as
// doubles, the comparison options built. None of it may fail once parse() has accepted it.
void read_as_the_algorithms_do(const request::run_request& parsed) {
  for (const auto& declaration : declared_parameters(parsed.algorithm)) {
    const std::string id = declaration["id"];
    if (!parsed.parameters.contains(id)) {
      require(!declaration.value("required", false), "required parameter '" + id + "' is missing after parse()");
      continue;
    }
    const auto& value = parsed.parameters[id];
    const std::string type = declaration.value("type", "");
    if (type == "integer") {
      const auto as_integer = value.get<std::int64_t>();
      require(static_cast<double>(as_integer) == value.get<double>(), id + " = " + value.dump() + " does not fit a 64-bit integer");
      if (declaration.contains("minimum"))
        require(static_cast<double>(as_integer) >= declaration["minimum"].get<double>(), id + " below its minimum");
      if (declaration.contains("maximum"))
        require(static_cast<double>(as_integer) <= declaration["maximum"].get<double>(), id + " above its maximum");
    } else if (type == "number") {
      require(std::isfinite(value.get<double>()), id + " is not finite");
    } else if (type == "string") {
      (void)value.get_ref<const std::string&>();
    } else if (type == "boolean") {
      (void)value.get<bool>();
    }
  }
  using namespace run::algorithms;
  read_typed<inspect_params, build_params, cut_params, compare_params, neighbours_params, export_params, report_params, synthesize_params>(parsed);
}

}  // namespace

void request_input(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const request::run_request parsed = request::parse(text);
    read_as_the_algorithms_do(parsed);
    // The report records the validated parameters, defaults filled in; sent again they are
    // accepted and give the same request.
    const nlohmann::json again = {{"algorithm", parsed.algorithm}, {"parameters", parsed.parameters}};
    const request::run_request reparsed = request::parse(again.dump());
    require(reparsed.parameters == parsed.parameters, "the validated parameters, sent again, parse differently");
    require(reparsed.output == parsed.output, "the output differs after a round trip");
  } catch (const error& e) {
    const std::string message = e.what();
    require(e.code() == status::bad_request, "a request error that is not bad_request: " + message);
    require(!message.empty(), "an empty error message");
    require(message.size() < 2048, "an error message of " + std::to_string(message.size()) + " bytes");
    require(is_utf8(message), "the error message is not UTF-8: " + message);
  }
}

}  // namespace urbandict::fuzz
