#include "request/request.hpp"

#include "core/error.hpp"
#include "request/json_check.hpp"
#include "request/schemas.hpp"

namespace urbandict::request {
namespace {

// Parsed once per process (the embedded text cannot change while it runs), each schema the
// checker reads checked for keywords it does not implement.
nlohmann::json loaded_algorithms() {
  nlohmann::json algorithms = nlohmann::json::parse(embedded_schema("algorithms.json"));
  for (const auto& [name, declaration] : algorithms["parameters"].items()) check_supported(declaration, "algorithms.json parameters." + name);
  return algorithms;
}

nlohmann::json loaded_envelope() {
  nlohmann::json envelope = nlohmann::json::parse(embedded_schema("request.schema.json"));
  check_supported(envelope, "request.schema.json");
  return envelope;
}

const nlohmann::json& schema(const char* name) {
  static const nlohmann::json algorithms = loaded_algorithms();
  static const nlohmann::json envelope = loaded_envelope();
  return std::string_view(name) == "algorithms.json" ? algorithms : envelope;
}

const nlohmann::json* find_algorithm(const std::string& id) {
  for (const auto& algorithm : schema("algorithms.json")["algorithms"])
    if (algorithm["id"] == id) return &algorithm;
  return nullptr;
}

std::string joined_ids(const nlohmann::json& ids) {
  std::string text;
  for (const auto& id : ids) text += (text.empty() ? "" : ", ") + id.get<std::string>();
  return text;
}

void check_parameters(const nlohmann::json& algorithm, nlohmann::json& parameters) {
  const auto& declared = schema("algorithms.json")["parameters"];
  const auto& accepted = algorithm["parameters"];
  const std::string id = algorithm["id"];
  const nlohmann::json lists = algorithm.value("lists", nlohmann::json::object());
  for (const auto& [name, value] : parameters.items()) {
    if (std::find(accepted.begin(), accepted.end(), name) == accepted.end())
      throw error(status::bad_request, "parameters." + shortened(name) + ": is not a parameter of '" + id +
                                           "' (it takes: " + joined_ids(accepted) + ")");
    if (value.is_array() && lists.contains(name)) {
      // A list where the algorithm takes one (build's eps): a result per value, so each value
      // is one the parameter takes, and no two are alike.
      const std::size_t most = lists[name];
      if (value.empty() || value.size() > most)
        throw error(status::bad_request, "parameters." + name + ": a list of 1 to " + std::to_string(most) + " values, not " + std::to_string(value.size()));
      for (std::size_t i = 0; i < value.size(); ++i) {
        if (auto violation = first_violation(value[i], declared[name], "parameters." + name + "[" + std::to_string(i) + "]"))
          throw error(status::bad_request, *violation);
        for (std::size_t j = 0; j < i; ++j)
          if (value[j] == value[i]) throw error(status::bad_request, "parameters." + name + ": " + shortened(value[i].dump()) + " is given twice");
      }
      continue;
    }
    if (auto violation = first_violation(value, declared[name], "parameters." + name))
      throw error(status::bad_request, *violation);
    // A path or a name with a NUL in it would be cut there by every C library below.
    if (value.is_string() && value.get_ref<const std::string&>().find('\0') != std::string::npos)
      throw error(status::bad_request, "parameters." + name + ": holds a NUL character");
  }
  for (const auto& name : algorithm["required"])
    if (!parameters.contains(name.get<std::string>()))
      throw error(status::bad_request, "parameters." + name.get<std::string>() + ": is required by '" + id + "'");
  for (const auto& group : algorithm["one_of_required"]) {
    bool any = false;
    for (const auto& name : group) any = any || parameters.contains(name.get<std::string>());
    if (!any) throw error(status::bad_request, "parameters: '" + id + "' needs at least one of " + joined_ids(group));
  }
  for (const auto& group : algorithm["mutually_exclusive"]) {
    int given = 0;
    for (const auto& name : group) given += parameters.contains(name.get<std::string>()) ? 1 : 0;
    if (given > 1) throw error(status::bad_request, "parameters: give only one of " + joined_ids(group));
  }
  for (const auto& [name, needed] : algorithm["requires"].items())
    if (parameters.contains(name) && !parameters.contains(needed.get<std::string>()))
      throw error(status::bad_request, "parameters." + name + ": needs parameters." + needed.get<std::string>());
  for (const auto& name : accepted) {
    const auto& definition = declared[name.get<std::string>()];
    if (!parameters.contains(name.get<std::string>()) && definition.contains("default"))
      parameters[name.get<std::string>()] = definition["default"];
  }
}

std::string text_or_empty(const nlohmann::json& p, const char* name) {
  return p.contains(name) ? p[name].get<std::string>() : std::string();
}

}  // namespace

run_request parse(const std::string& request_json) {
  nlohmann::json request = parse_bounded(request_json, "the request");
  if (auto violation = first_violation(request, schema("request.schema.json"), "request"))
    throw error(status::bad_request, *violation);
  run_request parsed;
  parsed.algorithm = request["algorithm"];
  const nlohmann::json* algorithm = find_algorithm(parsed.algorithm);
  if (algorithm == nullptr) throw error(status::bad_request, "request.algorithm: unknown algorithm '" + parsed.algorithm + "'");
  nlohmann::json parameters = request["parameters"];
  check_parameters(*algorithm, parameters);

  auto& in = parsed.inputs;
  if (parameters.contains("parcels")) in.parcels = vector_source{parameters["parcels"], text_or_empty(parameters, "parcels_layer")};
  if (parameters.contains("buildings")) in.buildings = vector_source{parameters["buildings"], text_or_empty(parameters, "buildings_layer")};
  in.height_field = text_or_empty(parameters, "height_field");
  in.floors_field = text_or_empty(parameters, "floors_field");
  in.storey_height_m = parameters.value("storey_height_m", in.storey_height_m);
  in.raster = text_or_empty(parameters, "raster");
  in.result = text_or_empty(parameters, "result");
  in.assume_crs = text_or_empty(parameters, "assume_crs");
  in.min_area_m2 = parameters.value("min_area_m2", in.min_area_m2);
  in.building_share_min = parameters.value("building_share_min", in.building_share_min);
  parsed.output = text_or_empty(parameters, "output");
  parsed.overwrite = parameters.value("overwrite", false);
  parsed.parameters = std::move(parameters);
  return parsed;
}

nlohmann::json algorithms_description() {
  const auto& source = schema("algorithms.json");
  nlohmann::json expanded = {{"schema", "urn:urbandict:schema:v1:algorithms"}, {"algorithms", nlohmann::json::array()}};
  for (const auto& algorithm : source["algorithms"]) {
    nlohmann::json entry = algorithm;
    entry["parameters"] = nlohmann::json::array();
    for (const auto& name : algorithm["parameters"]) {
      nlohmann::json parameter = source["parameters"][name.get<std::string>()];
      parameter["id"] = name;
      const auto& required = algorithm["required"];
      parameter["required"] = std::find(required.begin(), required.end(), name) != required.end();
      if (algorithm.contains("lists") && algorithm["lists"].contains(name.get<std::string>()))
        parameter["list_max_items"] = algorithm["lists"][name.get<std::string>()];
      entry["parameters"].push_back(std::move(parameter));
    }
    expanded["algorithms"].push_back(std::move(entry));
  }
  return expanded;
}

}  // namespace urbandict::request
