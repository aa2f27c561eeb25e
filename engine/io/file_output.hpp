#pragma once
// Outputs that are one plain file (an HTML report, a 3D model): the same rules as the
// datasets of layer_writer.hpp. Checked before the work starts; written to a temporary file
// beside the target and renamed over it when complete, so the target is whole or absent.
#include <string>
#include <string_view>
#include <vector>

namespace urbandict::io {

// The directory exists and may be written, the target is not a directory, not one of
// `input_files`, and exists only if `overwrite`. Throws urbandict::error(status::output).
void check_file_target(const std::string& target, bool overwrite, const std::vector<std::string>& input_files);

// Writes `bytes` to `target` through a temporary file beside it (flushed to disk, then renamed).
// Throws urbandict::error(status::output); no temporary file is left on failure.
void write_file(const std::string& target, std::string_view bytes);

}  // namespace urbandict::io
