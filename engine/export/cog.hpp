#pragma once
// Writing a raster as a Cloud-Optimised GeoTIFF (GDAL's COG driver: tiled, with overviews,
// readable by window over HTTP), the form of every image an export writes.
#include <string>

class GDALDataset;

namespace urbandict::exporting {

enum class image_compression { deflate, jpeg };

// DEFLATE (lossless, with a predictor) or JPEG (lossy, quality 90; 8-bit rasters of 1 or 3
// bands only: else urbandict::error(status::bad_request) naming the raster's type).
image_compression compression_named(const std::string& name);

// Copies `source` to `path` as a COG. Throws urbandict::error(status::output) with GDAL's words.
void write_cog(GDALDataset& source, const std::string& path, image_compression compression);

}  // namespace urbandict::exporting
