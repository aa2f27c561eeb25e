#include "io/input_paths.hpp"

#include <filesystem>

#include <cpl_vsi.h>

namespace urbandict::io {
namespace {

namespace fs = std::filesystem;

// A GDAL virtual file system path, a URL or a connection string: no file of the local file
// system to take relative to another. A ':' before the first '/' marks the last two.
bool is_virtual(const std::string& path) {
  if (path.rfind("/vsi", 0) == 0) return true;
  const std::size_t colon = path.find(':');
  return colon != std::string::npos && colon < path.find('/');
}

fs::path absolute_of(const std::string& path) {
  std::error_code ec;
  const fs::path out = fs::absolute(path, ec);
  return (ec ? fs::path(path) : out).lexically_normal();
}

bool exists(const std::string& path) {
  VSIStatBufL stat{};
  return VSIStatL(path.c_str(), &stat) == 0;
}

}  // namespace

recorded_input_path record_input_path(const std::string& input, const std::string& result) {
  if (is_virtual(input)) return {input, std::nullopt};
  const fs::path absolute = absolute_of(input);
  const fs::path relative = absolute.lexically_relative(absolute_of(result).parent_path());
  return {absolute.string(), relative.empty() ? std::nullopt : std::optional<std::string>(relative.string())};
}

std::optional<resolved_input_path> resolve_input_path(const std::string& result, const std::optional<std::string>& relative,
                                                      const std::optional<std::string>& absolute, const std::string& as_given) {
  if (!relative && !absolute) return resolved_input_path{as_given, "as_recorded"};
  if (relative) {
    // Joined to the result's directory as the user named it: a result given by a relative
    // path gives a relative input path, which names the same file from here.
    const std::string joined = (fs::path(result).parent_path() / *relative).lexically_normal().string();
    if (exists(joined)) return resolved_input_path{joined, "relative"};
  }
  if (absolute && exists(*absolute)) return resolved_input_path{*absolute, "absolute"};
  return std::nullopt;
}

}  // namespace urbandict::io
