#pragma once
// GDAL's file writers (GeoJSON, CSV, Shapefile in GDAL 3.6) do not check what VSIFWriteL,
// VSIFFlushL and VSIFCloseL return: on a full disk they write a cut file and report success.
// So the exports do not give GDAL a plain path but one under a GDAL virtual file system of
// ours, "/vsiud_checked/", which reads and writes the same local files with stdio and records
// every failed write, flush, truncate and close (its errno) against the directory a
// checked_writes watches. After closing its datasets, the export asks check(): a short write
// anywhere under the directory is an error, never a success over a truncated file.
#include <string>

namespace urbandict::io {

// The path GDAL is given to write `path` through the checked file system.
std::string checked_path(const std::string& path);

// Watches the files under `directory` (a staging directory) for failed writes while it lives.
class checked_writes {
public:
  explicit checked_writes(std::string directory);
  ~checked_writes();
  checked_writes(const checked_writes&) = delete;
  checked_writes& operator=(const checked_writes&) = delete;

  // Throws urbandict::error(status::output) naming `target`, the file and the OS error
  // ("disk full") of the first write under the directory that failed.
  void check(const std::string& target) const;

private:
  std::string m_directory;
};

}  // namespace urbandict::io
