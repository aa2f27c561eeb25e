#pragma once
// Writing a raster as a Cloud-Optimised GeoTIFF (GDAL's COG driver: tiled, with overviews,
// readable by window over HTTP), the form of every image an export writes.
#include <cstdint>
#include <string>
#include <vector>

#include "core/error.hpp"

class GDALDataset;

namespace urbandict::exporting {

enum class image_compression { deflate, jpeg };

// DEFLATE (lossless, with a predictor) or JPEG (lossy, quality 90; 8-bit rasters of 1 or 3
// bands only: else urbandict::error(status::bad_request) naming the raster's type).
image_compression compression_named(const std::string& name);

// An 8-bit image, `bands` (1 or 3) of width x height bytes each, as a PNG file's bytes (GDAL's
// PNG driver, in memory). Throws urbandict::error(`failure`, `message`) if GDAL cannot.
std::vector<std::uint8_t> png_bytes(int width, int height, const std::vector<std::vector<std::uint8_t>>& bands, status failure,
                                    const std::string& message);

// Copies `source` to `path` as a COG. Throws urbandict::error(status::output) with GDAL's words.
void write_cog(GDALDataset& source, const std::string& path, image_compression compression);

}  // namespace urbandict::exporting
