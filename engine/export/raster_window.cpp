#include "export/raster_window.hpp"

#include <algorithm>
#include <cmath>

namespace urbandict::exporting {

bool raster_window::bilinear(double x, double y, std::vector<double>& out) const {
  const double u = x - 0.5 - column, v = y - 0.5 - row;
  if (!(u >= 0 && v >= 0)) return false;
  const int i0 = static_cast<int>(u), j0 = static_cast<int>(v);
  if (i0 + 1 >= width || j0 + 1 >= height) return false;
  const double fu = u - i0, fv = v - j0;
  const std::size_t k = static_cast<std::size_t>(j0) * static_cast<std::size_t>(width) + static_cast<std::size_t>(i0);
  const std::size_t below = k + static_cast<std::size_t>(width);
  for (std::size_t b = 0; b < bands.size(); ++b) {
    const auto& p = bands[b];
    const double a = p[k], c = p[k + 1], d = p[below], e = p[below + 1];
    for (const double value : {a, c, d, e})
      if (!std::isfinite(value) || (nodata && value == *nodata)) return false;
    out[b] = (a * (1 - fu) + c * fu) * (1 - fv) + (d * (1 - fu) + e * fu) * fv;
  }
  return true;
}

raster_window read_raster_window(const io::raster_source& raster, double x0, double y0, double x1, double y1) {
  const auto& info = raster.info();
  raster_window w;
  w.nodata = info.nodata;
  if (!(std::isfinite(x0) && std::isfinite(y0) && std::isfinite(x1) && std::isfinite(y1))) return w;
  x0 = std::clamp(x0, -4.0, info.width + 4.0);
  x1 = std::clamp(x1, -4.0, info.width + 4.0);
  y0 = std::clamp(y0, -4.0, info.height + 4.0);
  y1 = std::clamp(y1, -4.0, info.height + 4.0);
  const int c0 = std::max(0, static_cast<int>(std::floor(x0)) - 2), r0 = std::max(0, static_cast<int>(std::floor(y0)) - 2);
  const int c1 = std::min(info.width, static_cast<int>(std::ceil(x1)) + 2), r1 = std::min(info.height, static_cast<int>(std::ceil(y1)) + 2);
  if (!(c1 > c0 && r1 > r0)) return w;
  w.column = c0;
  w.row = r0;
  w.width = c1 - c0;
  w.height = r1 - r0;
  for (int b = 1; b <= info.bands; ++b) w.bands.push_back(raster.read_window(b, c0, r0, w.width, w.height));
  return w;
}

}  // namespace urbandict::exporting
