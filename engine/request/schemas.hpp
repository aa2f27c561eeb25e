#pragma once
// The schemas of schemas/v1, compiled into the library (cmake/embed_schemas.cmake).
#include <string_view>

namespace urbandict::request {

// The text of schemas/v1/<name> (e.g. "algorithms.json"), or an empty view if there is none.
std::string_view embedded_schema(std::string_view name);

}  // namespace urbandict::request
