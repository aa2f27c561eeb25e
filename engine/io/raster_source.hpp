#pragma once
// A raster (orthophoto, DSM, height above ground) in any CRS, read-only. It is never loaded
// whole: values are read by window from the overview level that matches the sampling step,
// and GDAL's block cache keeps only the blocks those windows touch.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "io/crs.hpp"
#include "io/fingerprint.hpp"

class GDALDataset;

namespace urbandict::io {

struct overview_info {
  int width = 0;
  int height = 0;
  std::optional<double> pixel_size_m;
};

struct raster_info {
  std::string path;
  std::string driver;
  crs_description crs;
  int width = 0;
  int height = 0;
  int bands = 0;
  std::vector<std::string> band_types;
  double geotransform[6] = {0, 1, 0, 0, 0, 1};
  std::optional<double> pixel_size_m;    // ground size of a full-resolution pixel at the centre
  std::optional<double> nodata;          // of band 1
  std::vector<overview_info> overviews;  // of band 1, finest first
  std::vector<file_fingerprint> files;
};

class raster_source {
public:
  // Throws urbandict::error(status::input_open / input_invalid) naming the file.
  explicit raster_source(const std::string& path);
  ~raster_source();
  raster_source(const raster_source&) = delete;
  raster_source& operator=(const raster_source&) = delete;

  const raster_info& info() const noexcept { return m_info; }

  // The overview level (0 = full resolution, i = overview i-1) whose pixels are the coarsest
  // still no larger than step_m on the ground.
  int level_for_step(double step_m) const;

  // Band `band` (1-based) at points given in the raster's CRS, read at `level`, bilinear.
  // Points off the raster or touching nodata give nothing (masked, not zero).
  std::vector<std::optional<double>> sample(const std::vector<double>& x, const std::vector<double>& y, int band, int level) const;

  // Band `band` (1-based) at full resolution over the window of `width` x `height` pixels
  // from (column, row), row-major; the window must lie on the raster. Throws
  // urbandict::error(status::input_invalid) naming the file when the read fails.
  std::vector<double> read_window(int band, int column, int row, int width, int height) const;

private:
  GDALDataset* m_ds = nullptr;
  raster_info m_info;
};

}  // namespace urbandict::io
