#pragma once
// Input fingerprints: which files a source is made of, their sizes and SHA-256 digests, so a
// result can be traced to the exact bytes it was computed from.
#include <cstdint>
#include <string>
#include <vector>

namespace urbandict::io {

struct file_fingerprint {
  std::string path;
  std::uint64_t bytes = 0;
  std::string sha256;  // lowercase hex
};

// Reads the file once, in blocks, through GDAL's virtual file system (so /vsizip/, /vsigzip/
// and /vsicurl/ paths are read as GDAL reads them). Throws urbandict::error(status::input_open)
// if unreadable.
file_fingerprint fingerprint_file(const std::string& path);

}  // namespace urbandict::io
