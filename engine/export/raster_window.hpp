#pragma once
// A window of a raster at full resolution, every band, for bilinear reads at raster pixel
// coordinates (pixel edges at integers), as io::raster_source::sample reads one point.
#include <optional>
#include <vector>

#include "io/raster_source.hpp"

namespace urbandict::exporting {

struct raster_window {
  int column = 0, row = 0, width = 0, height = 0;
  std::vector<std::vector<double>> bands;  // row-major width x height
  std::optional<double> nodata;
  // Bilinear between the four pixel centres around (x, y); false off the window or where one
  // of them is nodata (or not finite).
  bool bilinear(double x, double y, std::vector<double>& out) const;
};

// The raster's pixels over the box (x0, y0)-(x1, y1) in pixel coordinates, grown by two
// pixels and clipped to the raster (empty when off it).
raster_window read_raster_window(const io::raster_source& raster, double x0, double y0, double x1, double y1);

}  // namespace urbandict::exporting
