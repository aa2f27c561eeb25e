#pragma once
// Where a result's inputs are, so that a command that reads them again (cut) finds them after
// the result and its inputs were moved together, or after the result alone was moved. A
// result records each input path twice: absolute, and relative to the result's directory. A
// GDAL virtual path (/vsizip/..., /vsicurl/...) or a connection string ("PG:...") has no
// relative form and is recorded as given.
#include <optional>
#include <string>

namespace urbandict::io {

struct recorded_input_path {
  std::string absolute;                 // the input path made absolute (lexically normal); a virtual path as given
  std::optional<std::string> relative;  // from the result's directory; none for a virtual path
};

// How `input` (as given to the run) is recorded by the result written at `result`.
recorded_input_path record_input_path(const std::string& input, const std::string& result);

// The path a rereading command uses, and which form it came from.
struct resolved_input_path {
  std::string path;
  std::string found;  // "relative" (to the result), "absolute", or "as_recorded" (a result without both forms)
};

// The first recorded form that exists: `relative` joined to the result's directory, then
// `absolute`. A result written before both forms were recorded gives neither: then the path
// as the run was given it (`as_given`), relative to the working directory. nullopt when
// neither recorded form exists.
std::optional<resolved_input_path> resolve_input_path(const std::string& result, const std::optional<std::string>& relative,
                                                      const std::optional<std::string>& absolute, const std::string& as_given);

}  // namespace urbandict::io
