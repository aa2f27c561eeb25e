#include "similarity/sampled_error.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <memory>
#include <span>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include <kissfft/kiss_fftr.h>

#include "similarity/fft_plan.hpp"

namespace urbandict::similarity {
namespace {

// e^{-i f alpha} for the bins f of a half spectrum, as e^{-i 16 k alpha} e^{-i j alpha} with
// f = 16 k + j: two sincos and two short rotor runs (16 steps each, drifting by about 1e-15,
// far below the float bins), then independent products the compiler vectorises. (A sincos
// per bin was an eighth of a city build; a rotor along all the bins is one long chain of
// dependent multiplications.) One table serves both channels.
struct turn_table {
  static constexpr std::size_t run = 16;
  std::vector<double> re, im;                // e^{-i f alpha}, f = 0 .. (bins rounded up to a run)
  std::vector<double> coarse_re, coarse_im;  // e^{-i run k alpha}
  void fill(std::size_t bins, double alpha) {
    const std::size_t coarse = (bins + run - 1) / run;
    double fine_re[run], fine_im[run];  // e^{-i j alpha}, j < run
    const double step_re = std::cos(alpha), step_im = -std::sin(alpha);
    const double big_re = std::cos(static_cast<double>(run) * alpha), big_im = -std::sin(static_cast<double>(run) * alpha);
    fine_re[0] = 1.0;
    fine_im[0] = 0.0;
    for (std::size_t j = 1; j < run; ++j) {
      fine_re[j] = fine_re[j - 1] * step_re - fine_im[j - 1] * step_im;
      fine_im[j] = fine_re[j - 1] * step_im + fine_im[j - 1] * step_re;
    }
    coarse_re.resize(coarse);
    coarse_im.resize(coarse);
    coarse_re[0] = 1.0;
    coarse_im[0] = 0.0;
    for (std::size_t k = 1; k < coarse; ++k) {
      coarse_re[k] = coarse_re[k - 1] * big_re - coarse_im[k - 1] * big_im;
      coarse_im[k] = coarse_re[k - 1] * big_im + coarse_im[k - 1] * big_re;
    }
    re.resize(coarse * run);
    im.resize(coarse * run);
    for (std::size_t k = 0; k < coarse; ++k)
      for (std::size_t j = 0; j < run; ++j) {
        re[k * run + j] = coarse_re[k] * fine_re[j] - coarse_im[k] * fine_im[j];
        im[k * run + j] = coarse_re[k] * fine_im[j] + coarse_im[k] * fine_re[j];
      }
  }
};

// One channel of b minus a placed on it, at b's N angles: the inverse FFT of
// B_f - A_f e^{-i f alpha} (conj(A_f) when mirrored), scaled by 1 / n for KISS FFT's inverse.
// In plain doubles: std::complex<double> products go through libgcc's __muldc3 (for its
// infinity rules), which with the sincos of every bin made this loop most of sampled_error.
void residual_channel(std::span<const std::complex<float>> a, std::span<const std::complex<float>> b, int n, const turn_table& turn,
                      bool mirrored, std::vector<float>& out) {
  out.resize(static_cast<std::size_t>(n));
  // Both absent (two structures without buildings): the residual is zero, no transform needed.
  if (a.empty() && b.empty()) {
    std::fill(out.begin(), out.end(), 0.0f);
    return;
  }
  thread_local std::vector<kiss_fft_cpx> turned;
  const std::size_t bins = static_cast<std::size_t>(n / 2 + 1);
  turned.resize(bins);
  // Either spectrum may be absent (a structure without buildings): its bins are zeros.
  const float* ap = a.empty() ? nullptr : reinterpret_cast<const float*>(a.data());
  const float* bp = b.empty() ? nullptr : reinterpret_cast<const float*>(b.data());
  const double sign = mirrored ? -1.0 : 1.0;
  const double scale = 1.0 / static_cast<double>(n);
  // One loop per case of which spectra are there, so that none tests it per bin.
  auto residual = [&](auto has_a, auto has_b) {
    for (std::size_t f = 0; f < bins; ++f) {
      double ar = 0, ai = 0, br = 0, bi = 0;
      if constexpr (decltype(has_a)::value) {
        ar = ap[2 * f];
        ai = sign * ap[2 * f + 1];
      }
      if constexpr (decltype(has_b)::value) {
        br = bp[2 * f];
        bi = bp[2 * f + 1];
      }
      const double tr = turn.re[f], ti = turn.im[f];
      turned[f] = {static_cast<float>((br - (ar * tr - ai * ti)) * scale), static_cast<float>((bi - (ar * ti + ai * tr)) * scale)};
    }
  };
  if (ap != nullptr && bp != nullptr) residual(std::true_type{}, std::true_type{});
  else if (ap != nullptr) residual(std::true_type{}, std::false_type{});
  else residual(std::false_type{}, std::true_type{});
  kiss_fftri(fft_plan(n, true), turned.data(), out.data());
}

}  // namespace

void residual_rays(const prepared& a, const prepared& b, double alpha, bool mirrored, std::vector<float>& parcel, std::vector<float>& building) {
  const int n = a.sig->samples;
  thread_local turn_table turn;
  turn.fill(static_cast<std::size_t>(n / 2 + 1), alpha);
  residual_channel(a.parcel_spectrum, b.parcel_spectrum, n, turn, mirrored, parcel);
  residual_channel(a.building_spectrum, b.building_spectrum, n, turn, mirrored, building);
}

double sampled_error(const prepared& a, const prepared& b, const comparison& c, const compare_options& o) {
  // The RMS over the N rays of b against a turned by its spectrum is what compare() measures
  // at that rotation (Parseval: the same sums over the same bins), so it is c.distance itself;
  // casting the turned rays by an inverse FFT per channel only gave it again to rounding, for
  // a tenth of the build's time on a diverse city. The max norm's compare() takes the largest
  // deviation at its rotation already.
  static_cast<void>(a);
  static_cast<void>(b);
  static_cast<void>(o);
  return c.distance;
}

double error_of_residuals(const prepared& a, const prepared& b, const comparison& c, const compare_options& o, std::span<const float> parcel,
                          std::span<const float> building) {
  const int n = a.sig->samples;
  const auto rays = static_cast<std::size_t>(n);
  if (n <= 0 || parcel.size() != rays || !(building.empty() || building.size() == rays))
    throw std::invalid_argument("error_of_residuals: the residuals are not one per ray of the signatures");
  const bool buildings = !building.empty();
  const double scale = o.units == error_units::relative && a.sig->mean_radius + b.sig->mean_radius > 0
                           ? 2.0 / (a.sig->mean_radius + b.sig->mean_radius)
                           : 1.0;
  // c's terms other than the geometric ones (image, height), which the residuals do not measure.
  const double measured = std::sqrt(o.parcel_weight * c.parcel_term * c.parcel_term + o.building_weight * c.building_term * c.building_term);
  const double others = std::max(0.0, c.distance - measured);
  if (o.norm != error_norm::rms) {
    // The largest deviation of each channel, combined as compare() combines its terms.
    double parcel_max = 0, building_max = 0;
    for (std::size_t j = 0; j < rays; ++j) {
      parcel_max = std::max(parcel_max, std::abs(static_cast<double>(parcel[j])));
      if (buildings) building_max = std::max(building_max, std::abs(static_cast<double>(building[j])));
    }
    return others + std::sqrt(o.parcel_weight * parcel_max * parcel_max + o.building_weight * building_max * building_max) * scale;
  }
  // Four running sums, not one: a single sum over the 512 rays is a chain of dependent
  // additions as long as the rest of this function.
  double sums[4] = {0, 0, 0, 0};
  for (std::size_t j = 0; j < rays; ++j) {
    const double dp = parcel[j];
    double sq = o.parcel_weight * dp * dp;
    if (buildings) sq += o.building_weight * static_cast<double>(building[j]) * building[j];
    sums[j % 4] += sq;
  }
  return others + std::sqrt((sums[0] + sums[1] + sums[2] + sums[3]) / n) * scale;
}

}  // namespace urbandict::similarity
