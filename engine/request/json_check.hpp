#pragma once
// A checker for the JSON Schema (draft 7) keywords our schemas use (Debian packages no C++ JSON
// Schema validator): type, enum, minimum, maximum, exclusiveMinimum, exclusiveMaximum,
// multipleOf, minLength, maxLength (in characters), properties, required, additionalProperties
// as a boolean. It reports the first violation with the path of the bad field, which is what a
// user needs to mend a request. Each keyword is proven against the JSON Schema Test Suite's
// draft 7 cases (tests/unit/request/json_schema_suite_test.cpp); a schema using a validation
// keyword it does not implement is refused when it is loaded (check_supported), so it never
// passes a value it should not.
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace urbandict::request {

// text, cut to at most max_bytes on a UTF-8 character boundary ("..." marks the cut): for
// quoting a value or a field name of the request in a message.
std::string shortened(const std::string& text, std::size_t max_bytes = 60);

// Throws urbandict::error(status::internal) naming the first draft-7 validation keyword of
// `schema` (at `path`, its subschemas included) that first_violation does not implement, such
// as pattern, items, oneOf or $ref, or an additionalProperties that is not a boolean. Other
// members (title, description, our own annotations) are not validation and pass.
void check_supported(const nlohmann::json& schema, const std::string& path);

// The first violation of `schema` by `value`, as "<path>: <what is wrong>", or nothing.
std::optional<std::string> first_violation(const nlohmann::json& value, const nlohmann::json& schema,
                                           const std::string& path);

// Parses JSON text, refusing nesting deeper than max_depth (deep nesting would otherwise
// recurse without bound). Throws urbandict::error(status::bad_request) naming `what`.
nlohmann::json parse_bounded(const std::string& text, const std::string& what, int max_depth = 64);

}  // namespace urbandict::request
