#include "request/json_check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>

#include "core/error.hpp"
#include "core/utf8.hpp"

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
    // 3.0 is an integer for JSON Schema, and so is 1e30 (its range is checked apart).
    const double d = v.is_number_float() ? v.get<double>() : 0.5;
    return std::isfinite(d) && std::floor(d) == d;
  }
  if (type == "number") return v.is_number();
  if (type == "string") return v.is_string();
  if (type == "array") return v.is_array();
  if (type == "object") return v.is_object();
  return false;
}

// -1, 0 or 1 as a < b, a == b, a > b: exact between integers, where doubles would make
// 2^63 - 1 and 2^63 the same number.
int compare_numbers(const nlohmann::json& a, const nlohmann::json& b) {
  if (a.is_number_integer() && b.is_number_integer()) {
    const bool a_negative = !a.is_number_unsigned() && a.get<std::int64_t>() < 0;
    const bool b_negative = !b.is_number_unsigned() && b.get<std::int64_t>() < 0;
    if (a_negative != b_negative) return a_negative ? -1 : 1;
    if (a_negative) {
      const auto x = a.get<std::int64_t>(), y = b.get<std::int64_t>();
      return (x > y) - (x < y);
    }
    const auto x = a.get<std::uint64_t>(), y = b.get<std::uint64_t>();
    return (x > y) - (x < y);
  }
  const double x = a.get<double>(), y = b.get<double>();
  return (x > y) - (x < y);
}

std::string shown(const nlohmann::json& v) { return shortened(v.dump()); }

// Whether value / step is a whole number: exactly between integers; between decimals to the
// rounding of doubles (0.0075 is a multiple of 0.0001, though fmod says it leaves 0.0001).
bool multiple_of(const nlohmann::json& value, const nlohmann::json& step) {
  if (value.is_number_integer() && step.is_number_integer() && !step.is_number_unsigned() && step.get<std::int64_t>() > 0 &&
      !value.is_number_unsigned())
    return value.get<std::int64_t>() % step.get<std::int64_t>() == 0;
  const double q = value.get<double>() / step.get<double>();
  return std::isfinite(q) && std::abs(q - std::round(q)) <= 1e-9 * std::max(1.0, std::abs(q));
}

// Characters (code points) of UTF-8 text, as JSON Schema counts a string's length: every byte
// that does not continue a character starts one.
std::size_t characters(const std::string& text) {
  std::size_t n = 0;
  for (const char c : text) n += (static_cast<unsigned char>(c) & 0xC0) != 0x80 ? 1 : 0;
  return n;
}

}  // namespace

std::string shortened(const std::string& text, std::size_t max_bytes) {
  if (text.size() <= max_bytes) return text;
  // Cut on a character boundary: the message must stay UTF-8.
  std::size_t cut = max_bytes - 3;
  while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;
  return text.substr(0, cut) + "...";
}

void check_supported(const nlohmann::json& schema, const std::string& path) {
  if (!schema.is_object()) throw error(status::internal, "schema " + path + ": a schema that is not an object is not supported");
  // Draft 7's validation keywords that first_violation does not implement.
  static const char* const unsupported[] = {
      "$ref", "items", "additionalItems", "contains", "maxItems", "minItems", "uniqueItems", "pattern", "patternProperties",
      "propertyNames", "dependencies", "if", "then", "else", "allOf", "anyOf", "oneOf", "not", "const", "format",
      "maxProperties", "minProperties", "definitions", "contentMediaType", "contentEncoding"};
  for (const char* keyword : unsupported)
    if (schema.contains(keyword))
      throw error(status::internal, "schema " + path + ": the keyword '" + keyword + "' is not supported by urbandict's checker");
  if (auto it = schema.find("additionalProperties"); it != schema.end() && !it->is_boolean())
    throw error(status::internal, "schema " + path + ": an additionalProperties that is a schema is not supported by urbandict's checker (give true or false)");
  if (auto it = schema.find("properties"); it != schema.end()) {
    if (!it->is_object()) throw error(status::internal, "schema " + path + ": properties must be an object");
    for (const auto& [name, member] : it->items()) check_supported(member, path + ".properties." + name);
  }
}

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
    const bool vowel = wanted == "integer" || wanted == "object" || wanted == "array";
    if (!ok) return path + ": must be " + (vowel ? "an " : "a ") + wanted + ", not " + json_type_name(value) + " " + shown(value);
  }
  if (auto it = schema.find("enum"); it != schema.end()) {
    bool found = false;
    for (const auto& choice : *it) found = found || choice == value;
    if (!found) return path + ": must be one of " + it->dump() + ", not " + shown(value);
  }
  if (value.is_number()) {
    const double x = value.get<double>();
    if (auto it = schema.find("minimum"); it != schema.end() && compare_numbers(value, *it) < 0)
      return path + ": must be at least " + it->dump() + ", not " + shown(value);
    if (auto it = schema.find("maximum"); it != schema.end() && compare_numbers(value, *it) > 0)
      return path + ": must be at most " + it->dump() + ", not " + shown(value);
    if (auto it = schema.find("exclusiveMinimum"); it != schema.end() && compare_numbers(value, *it) <= 0)
      return path + ": must be greater than " + it->dump() + ", not " + shown(value);
    if (auto it = schema.find("exclusiveMaximum"); it != schema.end() && compare_numbers(value, *it) >= 0)
      return path + ": must be less than " + it->dump() + ", not " + shown(value);
    if (auto it = schema.find("multipleOf"); it != schema.end() && !multiple_of(value, *it))
      return path + ": must be a multiple of " + it->dump() + ", not " + shown(value);
    // An integer written as a float is read back as an int64: 2^63 itself passes a maximum of
    // 2^63 - 1 compared in doubles, and would overflow.
    if (value.is_number_float() && std::abs(x) >= 9223372036854775808.0 && schema.contains("type") && schema["type"] == "integer")
      return path + ": must fit in 64 bits, not " + shown(value);
  }
  if (value.is_string()) {
    const auto length = characters(value.get_ref<const std::string&>());
    if (auto it = schema.find("minLength"); it != schema.end() && length < it->get<std::size_t>())
      return path + ": must be at least " + it->dump() + " characters long";
    if (auto it = schema.find("maxLength"); it != schema.end() && length > it->get<std::size_t>())
      return path + ": is " + std::to_string(length) + " characters long, more than the " + it->dump() + " allowed";
  }
  if (value.is_object()) {
    if (auto it = schema.find("required"); it != schema.end()) {
      for (const auto& name : *it)
        if (!value.contains(name.get<std::string>())) return path + ": the field '" + name.get<std::string>() + "' is required";
    }
    const auto properties = schema.find("properties");
    const auto additional = schema.find("additionalProperties");
    for (const auto& [key, member] : value.items()) {
      const std::string member_path = path + "." + shortened(key);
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
    // The parser's message quotes the bytes it last read, which may be anything.
    throw error(status::bad_request, what + " is not valid JSON: " + as_utf8(e.what()));
  }
  if (too_deep) throw error(status::bad_request, what + " nests deeper than " + std::to_string(max_depth) + " levels");
  return parsed;
}

}  // namespace urbandict::request
