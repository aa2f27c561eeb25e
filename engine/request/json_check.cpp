#include "request/json_check.hpp"

#include <cmath>
#include <sstream>

#include "core/error.hpp"

namespace urbandict::request {
namespace {

std::string json_type_name(const nlohmann::json& v) {
  if (v.is_null()) return "null";
  if (v.is_boolean()) return "boolean";
  if (v.is_number_integer() || v.is_number_unsigned()) return "integer";
  if (v.is_number_float()) return "number";
  if (v.is_string()) return "string";
  if (v.is_array()) return "array";
  return "object";
}

bool has_type(const nlohmann::json& v, const std::string& type) {
  if (type == "null") return v.is_null();
  if (type == "boolean") return v.is_boolean();
  if (type == "integer") {
    if (v.is_number_integer() || v.is_number_unsigned()) return true;
    // 3.0 is an integer for JSON Schema.
    return v.is_number_float() && v.get<double>() == static_cast<double>(static_cast<long long>(v.get<double>()));
  }
  if (type == "number") return v.is_number();
  if (type == "string") return v.is_string();
  if (type == "array") return v.is_array();
  if (type == "object") return v.is_object();
  return false;
}

std::string shown(const nlohmann::json& v) {
  std::string text = v.dump();
  if (text.size() > 60) text = text.substr(0, 57) + "...";
  return text;
}

}  // namespace

std::optional<std::string> first_violation(const nlohmann::json& value, const nlohmann::json& schema,
                                           const std::string& path) {
  if (auto it = schema.find("type"); it != schema.end()) {
    bool ok = false;
    std::string wanted;
    if (it->is_array()) {
      for (const auto& t : *it) {
        ok = ok || has_type(value, t.get<std::string>());
        wanted += (wanted.empty() ? "" : " or ") + t.get<std::string>();
      }
    } else {
      wanted = it->get<std::string>();
      ok = has_type(value, wanted);
    }
    if (!ok) return path + ": must be " + (wanted == "integer" ? "an " : "a ") + wanted + ", not " + json_type_name(value) + " " + shown(value);
  }
  if (auto it = schema.find("enum"); it != schema.end()) {
    bool found = false;
    for (const auto& choice : *it) found = found || choice == value;
    if (!found) return path + ": must be one of " + it->dump() + ", not " + shown(value);
  }
  if (value.is_number()) {
    const double x = value.get<double>();
    if (auto it = schema.find("minimum"); it != schema.end() && x < it->get<double>())
      return path + ": must be at least " + it->dump() + ", not " + shown(value);
    if (auto it = schema.find("maximum"); it != schema.end() && x > it->get<double>())
      return path + ": must be at most " + it->dump() + ", not " + shown(value);
    if (auto it = schema.find("exclusiveMinimum"); it != schema.end() && x <= it->get<double>())
      return path + ": must be greater than " + it->dump() + ", not " + shown(value);
    if (auto it = schema.find("exclusiveMaximum"); it != schema.end() && x >= it->get<double>())
      return path + ": must be less than " + it->dump() + ", not " + shown(value);
    if (auto it = schema.find("multipleOf"); it != schema.end() && std::fmod(x, it->get<double>()) != 0)
      return path + ": must be a multiple of " + it->dump() + ", not " + shown(value);
  }
  if (value.is_string()) {
    const auto length = value.get_ref<const std::string&>().size();
    if (auto it = schema.find("minLength"); it != schema.end() && length < it->get<std::size_t>())
      return path + ": must be at least " + it->dump() + " characters long";
    if (auto it = schema.find("maxLength"); it != schema.end() && length > it->get<std::size_t>())
      return path + ": is " + std::to_string(length) + " bytes long, more than the " + it->dump() + " allowed";
  }
  if (value.is_object()) {
    if (auto it = schema.find("required"); it != schema.end()) {
      for (const auto& name : *it)
        if (!value.contains(name.get<std::string>())) return path + ": the field '" + name.get<std::string>() + "' is required";
    }
    const auto properties = schema.find("properties");
    const auto additional = schema.find("additionalProperties");
    for (const auto& [key, member] : value.items()) {
      const std::string member_path = path + "." + key;
      if (properties != schema.end() && properties->contains(key)) {
        if (auto v = first_violation(member, (*properties)[key], member_path)) return v;
      } else if (additional != schema.end() && additional->is_boolean() && !additional->get<bool>()) {
        return member_path + ": is not a known field";
      }
    }
  }
  return std::nullopt;
}

nlohmann::json parse_bounded(const std::string& text, const std::string& what, int max_depth) {
  bool too_deep = false;
  auto limit_depth = [&](int depth, nlohmann::json::parse_event_t, nlohmann::json&) {
    if (depth > max_depth) too_deep = true;
    return !too_deep;
  };
  nlohmann::json parsed;
  try {
    parsed = nlohmann::json::parse(text, limit_depth);
  } catch (const nlohmann::json::exception& e) {
    if (too_deep) throw error(status::bad_request, what + " nests deeper than " + std::to_string(max_depth) + " levels");
    throw error(status::bad_request, what + " is not valid JSON: " + e.what());
  }
  if (too_deep) throw error(status::bad_request, what + " nests deeper than " + std::to_string(max_depth) + " levels");
  return parsed;
}

}  // namespace urbandict::request
