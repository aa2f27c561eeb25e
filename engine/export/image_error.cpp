#include "export/image_error.hpp"

#include <algorithm>
#include <cmath>

namespace urbandict::exporting {

image_error_sums image_error(const std::vector<double>& original, const std::vector<double>& rebuilt, const std::vector<unsigned char>& inside,
                             int width, int height, double range) {
  constexpr int half = 3;  // the 7 x 7 window
  const double c1 = (0.01 * range) * (0.01 * range), c2 = (0.03 * range) * (0.03 * range);
  image_error_sums sums;
  auto at = [&](int x, int y) { return static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x); };
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const std::size_t i = at(x, y);
      if (!inside[i]) continue;
      const double d = (original[i] - rebuilt[i]) / range;
      sums.squared += d * d;
      ++sums.samples;
      double n = 0, sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
      for (int v = std::max(0, y - half); v <= std::min(height - 1, y + half); ++v)
        for (int u = std::max(0, x - half); u <= std::min(width - 1, x + half); ++u) {
          const std::size_t j = at(u, v);
          if (!inside[j]) continue;
          const double a = original[j], b = rebuilt[j];
          n += 1;
          sa += a;
          sb += b;
          saa += a * a;
          sbb += b * b;
          sab += a * b;
        }
      const double ma = sa / n, mb = sb / n;
      const double va = std::max(0.0, saa / n - ma * ma), vb = std::max(0.0, sbb / n - mb * mb), cov = sab / n - ma * mb;
      sums.ssim += ((2 * ma * mb + c1) * (2 * cov + c2)) / ((ma * ma + mb * mb + c1) * (va + vb + c2));
    }
  return sums;
}

std::optional<double> psnr_db(const image_error_sums& sums) {
  if (sums.samples == 0) return std::nullopt;
  const double mse = sums.squared / static_cast<double>(sums.samples);
  if (!(mse > 0)) return identical_psnr_db;
  return std::min(identical_psnr_db, -10.0 * std::log10(mse));
}

std::optional<double> mean_ssim(const image_error_sums& sums) {
  if (sums.samples == 0) return std::nullopt;
  return sums.ssim / static_cast<double>(sums.samples);
}

}  // namespace urbandict::exporting
