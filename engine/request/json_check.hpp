#pragma once
// A checker for the JSON Schema keywords our schemas use (Debian packages no C++ JSON Schema
// validator): type, enum, minimum, maximum, exclusiveMinimum, exclusiveMaximum, multipleOf, minLength,
// maxLength, properties, required, additionalProperties: false. It reports the first
// violation with the path of the bad field, which is what a user needs to mend a request.
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace urbandict::request {

// text, cut to at most max_bytes on a UTF-8 character boundary ("..." marks the cut): for
// quoting a value or a field name of the request in a message.
std::string shortened(const std::string& text, std::size_t max_bytes = 60);

// The first violation of `schema` by `value`, as "<path>: <what is wrong>", or nothing.
std::optional<std::string> first_violation(const nlohmann::json& value, const nlohmann::json& schema,
                                           const std::string& path);

// Parses JSON text, refusing nesting deeper than max_depth (deep nesting would otherwise
// recurse without bound). Throws urbandict::error(status::bad_request) naming `what`.
nlohmann::json parse_bounded(const std::string& text, const std::string& what, int max_depth = 64);

}  // namespace urbandict::request
