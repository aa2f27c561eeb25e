#include "similarity/sampled_error.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <memory>
#include <stdexcept>
#include <vector>

#include <kissfft/kiss_fftr.h>

#include "similarity/fft_plan.hpp"

namespace urbandict::similarity {
namespace {

// One channel of b minus a placed on it, at b's N angles: the inverse FFT of
// B_f - A_f e^{-i f alpha} (conj(A_f) when mirrored), scaled by 1 / n for KISS FFT's inverse.
void residual_channel(const std::vector<std::complex<float>>& a, const std::vector<std::complex<float>>& b, int n, double alpha,
                      bool mirrored, std::vector<float>& out) {
  out.resize(static_cast<std::size_t>(n));
  // Both absent (two structures without buildings): the residual is zero, no transform needed.
  if (a.empty() && b.empty()) {
    std::fill(out.begin(), out.end(), 0.0f);
    return;
  }
  thread_local std::vector<kiss_fft_cpx> turned;
  // Either spectrum may be absent (a structure without buildings): its bins are zeros.
  turned.resize(static_cast<std::size_t>(n / 2 + 1));
  // e^{-i f alpha} by a rotor, exact (sincos) every 16 bins: one sincos per bin was an eighth
  // of a city build; the recurrence drifts by about 1e-15 in 16 steps, far below the float bins.
  constexpr std::size_t exact_every = 16;
  const std::complex<double> step = std::polar(1.0, -alpha);
  std::complex<double> turn = 1.0;
  for (std::size_t f = 0; f < turned.size(); ++f) {
    if (f % exact_every == 0) turn = std::polar(1.0, -static_cast<double>(f) * alpha);
    const std::complex<double> bin = a.empty() ? 0.0 : std::complex<double>(a[f]);
    const std::complex<double> s = mirrored ? std::conj(bin) : bin;
    const std::complex<double> own = b.empty() ? 0.0 : std::complex<double>(b[f]);
    const std::complex<double> v = (own - s * turn) / static_cast<double>(n);
    turned[f] = {static_cast<float>(v.real()), static_cast<float>(v.imag())};
    turn *= step;
  }
  kiss_fftri(fft_plan(n, true), turned.data(), out.data());
}

}  // namespace

void residual_rays(const prepared& a, const prepared& b, double alpha, bool mirrored, std::vector<float>& parcel, std::vector<float>& building) {
  const int n = a.sig->samples;
  residual_channel(a.parcel_spectrum, b.parcel_spectrum, n, alpha, mirrored, parcel);
  residual_channel(a.building_spectrum, b.building_spectrum, n, alpha, mirrored, building);
}

double sampled_error(const prepared& a, const prepared& b, const comparison& c, const compare_options& o) {
  if (o.norm != error_norm::rms) return c.distance;
  const int n = a.sig->samples;
  const int k = a.sig->angles;
  if (n <= 0 || k <= 0 || n % k != 0) return c.distance;
  const int oversample = n / k;
  thread_local std::vector<float> parcel, building;
  residual_rays(a, b, c.rotation_deg * M_PI / 180.0, c.mirrored, parcel, building);
  thread_local std::vector<double> grid;
  grid.assign(static_cast<std::size_t>(oversample), 0.0);
  double all = 0;
  for (int j = 0; j < n; ++j) {
    const double dp = parcel[static_cast<std::size_t>(j)];
    const double db = building[static_cast<std::size_t>(j)];
    const double sq = o.parcel_weight * dp * dp + o.building_weight * db * db;
    all += sq;
    grid[static_cast<std::size_t>(j % oversample)] += sq;
  }
  double worst = std::sqrt(all / n);
  for (const double g : grid) worst = std::max(worst, std::sqrt(g / k));
  const double scale = o.units == error_units::relative && a.sig->mean_radius + b.sig->mean_radius > 0
                           ? 2.0 / (a.sig->mean_radius + b.sig->mean_radius)
                           : 1.0;
  const double measured = std::sqrt(o.parcel_weight * c.parcel_term * c.parcel_term + o.building_weight * c.building_term * c.building_term);
  return std::max(c.distance, c.distance - measured + worst * scale);
}

}  // namespace urbandict::similarity
