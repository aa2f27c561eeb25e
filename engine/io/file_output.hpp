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

// The hidden name every output is written under before it is renamed into place:
// ".<name>.partial-<pid>" beside the target, plus `suffix` (GDAL picks some formats by the
// extension, so the GeoPackage writer gives it).
std::string partial_path(const std::string& target, const std::string& suffix = "");

// Removes what runs killed while writing `target` left beside it: the partial_path() files (and
// their SQLite journals, or a staged directory) of processes that no longer exist on this
// machine. A process killed by SIGKILL cannot remove its own; the next run to the same target
// does. The partials of live processes, this one included, are left alone. (The check is of
// this machine's processes: a directory shared with another host's runs is not for this.)
void remove_abandoned_partials(const std::string& target);

}  // namespace urbandict::io
