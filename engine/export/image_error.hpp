#pragma once
// How far a rebuilt image is from the original over a footprint, on the pixels inside a mask
// only: PSNR, and SSIM (Wang, Bovik, Sheikh and Simoncelli, 2004) as the mean over the mask's
// pixels of the index on the 7 x 7 window around each (the window's pixels outside the mask
// left out), with the paper's constants K1 = 0.01 and K2 = 0.03 of the data range L. Bands
// are pooled: each band's differences are divided by its own L first.
#include <cstdint>
#include <optional>
#include <vector>

namespace urbandict::exporting {

struct image_error_sums {
  double squared = 0;       // sum of (difference / L)^2
  double ssim = 0;          // sum of the per-pixel index
  std::int64_t samples = 0;  // pixels x bands
  void add(const image_error_sums& other) noexcept {
    squared += other.squared;
    ssim += other.ssim;
    samples += other.samples;
  }
};

// One band of one window: `original` and `rebuilt` row-major, `width` x `height`; `inside` 1
// where the pixel counts. `range` is the band's L (> 0).
image_error_sums image_error(const std::vector<double>& original, const std::vector<double>& rebuilt, const std::vector<unsigned char>& inside,
                             int width, int height, double range);

// PSNR in dB, at most `identical_psnr_db` (an exact copy has no finite PSNR); none without samples.
inline constexpr double identical_psnr_db = 100.0;
std::optional<double> psnr_db(const image_error_sums& sums);
std::optional<double> mean_ssim(const image_error_sums& sums);

}  // namespace urbandict::exporting
