#include "similarity/align.hpp"

// compare() and the spectral lower bound of align.hpp: the product spectrum, the K-step search
// by inverse FFT and the refinement of its peak. The structures' spectra they read are made in
// spectra.cpp.
#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <tuple>

#include <kissfft/kiss_fftr.h>

#include "similarity/batch.hpp"
#include "similarity/fft_plan.hpp"
#include "similarity/image_signature.hpp"
#include "similarity/sampled_error.hpp"

namespace urbandict::similarity {
namespace {

using cpx = std::complex<double>;

// The refinement works on the product spectrum C_f = conj(A_f) B_f (A_f B_f for the mirror) of
// the N rays, whose trigonometric interpolation is the cross-correlation
//   X(alpha) = sum_j a_j b(theta_j + alpha)
//            = (C_0 + 2 sum_{0<f<N/2} Re(C_f e^{i f alpha}) + C_{N/2} cos(N alpha / 2)) / N.
// It is held structure-of-arrays, with the bin weights (1 at bins 0 and N/2, else 2) folded in
// and zeros up to a multiple of `lanes` bins, so that one pass over it is `lanes` independent
// recurrences that GCC turns into SIMD: the rotor e^{i f alpha} of bin f + lanes is that of f
// times e^{i lanes alpha}, so each lane's recurrence is N / (2 lanes) steps long, not N / 2 (a
// serial chain of complex products, which was most of the time of a comparison). The Nyquist
// bin's product is real (both spectra are real there), so treating it as the others with
// weight 1 gives C_{N/2} cos(N alpha / 2).
constexpr std::size_t lanes = 8;

// The kernels run as AVX-512, AVX2 + FMA or plain x86-64, chosen when the library loads (as in
// batch.cpp; sanitizer builds keep one plain version, whose resolver would run before the
// sanitizer's runtime is up). The result on one machine is the same on every run and thread.
#if defined(URBANDICT_SANITIZED) || defined(__SANITIZE_THREAD__) || defined(__SANITIZE_ADDRESS__)
#define URBANDICT_ALIGN_CLONES
#else
#define URBANDICT_ALIGN_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#endif

struct product_spectrum {
  std::vector<double> re, im;     // the weighted sum of both channels' products, which the search maximises
  std::vector<double> frequency;  // f, per bin
  std::size_t bins = 0;           // N/2 + 1 padded to a multiple of lanes
  int n = 0;                      // N
};

// One thread's workspace: compare() allocates nothing once it has run at a size.
product_spectrum& workspace(std::size_t half, int n) {
  // Safe per thread: resized here and refilled by fill_products on every call, no state across calls.
  thread_local product_spectrum p;
  const std::size_t bins = (half + lanes - 1) / lanes * lanes;
  if (p.bins != bins || p.n != n) {
    p.re.assign(bins, 0.0);
    p.im.assign(bins, 0.0);
    p.frequency.resize(bins);
    for (std::size_t f = 0; f < bins; ++f) p.frequency[f] = static_cast<double>(f);
    p.bins = bins;
    p.n = n;
  }
  return p;
}

// The bin's weight in the half spectrum: 1 at bins 0 and N/2, which appear once in the full
// spectrum, 2 for the others, which stand for themselves and their conjugates.
double bin_weight(std::size_t f, int n) { return (f == 0 || 2 * f == static_cast<std::size_t>(n)) ? 1.0 : 2.0; }

// A channel whose spectrum is zero on either side (its energy is a sum of squares of the
// spectrum, so 0 only when every bin is exactly 0; such a spectrum is not even kept) contributes
// exact zeros to every sum.
bool skips_building(const prepared& a, const prepared& b, const compare_options&) {
  return a.building_energy == 0 || b.building_energy == 0;
}

// The weighted sum over both channels of the products conj(A_f) B_f (A_f B_f mirrored), the
// bins' weights folded in. Only the sum: the search needs nothing else, and each channel's
// correlation at the final angle is taken from the spectra themselves (channel_correlations).
URBANDICT_ALIGN_CLONES
void fill_products(product_spectrum& p, const prepared& a, const prepared& b, const compare_options& o, bool mirrored) {
  const std::size_t half = a.parcel_spectrum.size();
  // std::complex<float> is laid out as two floats (real, imaginary), by the standard; every
  // product below is taken in double (a double operand promotes the float one).
  const float* ap = reinterpret_cast<const float*>(a.parcel_spectrum.data());
  const float* ab = reinterpret_cast<const float*>(a.building_spectrum.data());
  const float* bp = reinterpret_cast<const float*>(b.parcel_spectrum.data());
  const float* bb = reinterpret_cast<const float*>(b.building_spectrum.data());
  // Mirroring A (theta -> -theta) conjugates its spectrum, so the mirror's product A B is
  // conj(conj(A)) B.
  const double sign = mirrored ? -1.0 : 1.0;
  // conj(x) z = (xr zr + xi zi) + i (xr zi - xi zr), x = A or its conjugate, weights folded in x.
  const double wp = 2 * o.parcel_weight, wb = 2 * o.building_weight;
  double* cr = p.re.data();
  double* ci = p.im.data();
  if (skips_building(a, b, o)) {
    // No building on one side: that channel's products are all exactly 0 and the sum is the
    // parcel's alone (bit for bit: adding a zero product changes nothing), without reading the
    // building spectra, half of what a comparison reads from memory.
    for (std::size_t f = 0; f < half; ++f) {
      const double xr = wp * ap[2 * f], xi = sign * wp * ap[2 * f + 1];
      cr[f] = xr * bp[2 * f] + xi * bp[2 * f + 1];
      ci[f] = xr * bp[2 * f + 1] - xi * bp[2 * f];
    }
  } else {
    for (std::size_t f = 0; f < half; ++f) {
      const double xr = wp * ap[2 * f], xi = sign * wp * ap[2 * f + 1];
      const double yr = wb * ab[2 * f], yi = sign * wb * ab[2 * f + 1];
      cr[f] = xr * bp[2 * f] + xi * bp[2 * f + 1] + yr * bb[2 * f] + yi * bb[2 * f + 1];
      ci[f] = xr * bp[2 * f + 1] - xi * bp[2 * f] + yr * bb[2 * f + 1] - yi * bb[2 * f];
    }
  }
  // Bins 0 and N/2 count once (a power of two: halving is exact).
  for (std::size_t f : {std::size_t{0}, half - 1})
    if (bin_weight(f, p.n) == 1.0) {
      cr[f] *= 0.5;
      ci[f] *= 0.5;
    }
}

// e^{i alpha}, as (cos alpha, sin alpha).
struct turn {
  double c = 1, s = 0;
  static turn of(double alpha) { return {std::cos(alpha), std::sin(alpha)}; }
  // e^{i (alpha + delta)} from this one: for the small steps of a refinement, e^{i delta} by its
  // Taylor series (to delta^12 / 12!, below 1e-17 for |delta| < 0.125, where a step of K = 64
  // is 0.098), a few multiplications where cos and sin were a twelfth of a comparison.
  turn by(double delta, double alpha_after) const {
    if (!(std::abs(delta) < 0.125)) return of(alpha_after);
    const double d2 = delta * delta;
    const double cd = 1 - d2 / 2 * (1 - d2 / 12 * (1 - d2 / 30 * (1 - d2 / 56 * (1 - d2 / 90 * (1 - d2 / 132)))));
    const double sd = delta * (1 - d2 / 6 * (1 - d2 / 20 * (1 - d2 / 42 * (1 - d2 / 72 * (1 - d2 / 110)))));
    return {c * cd - s * sd, s * cd + c * sd};
  }
};

// e^{i j alpha} for j < lanes, and e^{i lanes alpha}, the step of every lane.
struct rotors {
  double re[lanes], im[lanes];
  double step_re, step_im;
  explicit rotors(double alpha) : rotors(turn::of(alpha)) {}
  explicit rotors(turn t) {
    const double c = t.c, s = t.s;
    re[0] = 1.0;
    im[0] = 0.0;
    for (std::size_t j = 1; j < lanes; ++j) {
      re[j] = re[j - 1] * c - im[j - 1] * s;
      im[j] = re[j - 1] * s + im[j - 1] * c;
    }
    step_re = re[lanes - 1] * c - im[lanes - 1] * s;
    step_im = re[lanes - 1] * s + im[lanes - 1] * c;
  }
};

struct peak_slope {
  double value = 0, first = 0, second = 0;  // X(alpha), X'(alpha), X''(alpha)
};

// X and its first two derivatives at alpha, in one pass over a product spectrum.
URBANDICT_ALIGN_CLONES
peak_slope correlation_slope(const double* cr, const double* ci, const double* frequency, std::size_t bins, int n, turn alpha) {
  rotors r(alpha);
  double v[lanes] = {}, d1[lanes] = {}, d2[lanes] = {};
  for (std::size_t f0 = 0; f0 < bins; f0 += lanes) {
    for (std::size_t j = 0; j < lanes; ++j) {
      const double x = cr[f0 + j], y = ci[f0 + j], fq = frequency[f0 + j];
      const double re = x * r.re[j] - y * r.im[j];  // Re(C_f e^{i f alpha})
      const double im = x * r.im[j] + y * r.re[j];
      v[j] += re;
      d1[j] -= fq * im;
      d2[j] -= fq * fq * re;
      const double next = r.re[j] * r.step_re - r.im[j] * r.step_im;
      r.im[j] = r.re[j] * r.step_im + r.im[j] * r.step_re;
      r.re[j] = next;
    }
  }
  peak_slope out;
  for (std::size_t j = 0; j < lanes; ++j) {
    out.value += v[j];
    out.first += d1[j];
    out.second += d2[j];
  }
  out.value /= n;
  out.first /= n;
  out.second /= n;
  return out;
}

// X alone at alpha: the pass that ends a refinement, which needs no derivatives.
URBANDICT_ALIGN_CLONES
double correlation_value(const double* cr, const double* ci, std::size_t bins, int n, turn alpha) {
  rotors r(alpha);
  double v[lanes] = {};
  for (std::size_t f0 = 0; f0 < bins; f0 += lanes) {
    for (std::size_t j = 0; j < lanes; ++j) {
      v[j] += cr[f0 + j] * r.re[j] - ci[f0 + j] * r.im[j];
      const double next = r.re[j] * r.step_re - r.im[j] * r.step_im;
      r.im[j] = r.re[j] * r.step_im + r.im[j] * r.step_re;
      r.re[j] = next;
    }
  }
  double out = 0;
  for (std::size_t j = 0; j < lanes; ++j) out += v[j];
  return out / n;
}

// Each channel's correlation X at alpha, from the spectra themselves, in one pass (with the
// building channel only when `building`: a separate instance, so the loop has no branch;
// inlined into each clone of channel_correlations, so that it is compiled for its target).
template <bool building>
__attribute__((always_inline)) inline std::pair<double, double> channel_correlations_of(const prepared& a, const prepared& b, bool mirrored, double alpha) {
  const std::size_t half = a.parcel_spectrum.size();
  const float* ap = reinterpret_cast<const float*>(a.parcel_spectrum.data());
  const float* ab = reinterpret_cast<const float*>(a.building_spectrum.data());
  const float* bp = reinterpret_cast<const float*>(b.parcel_spectrum.data());
  const float* bb = reinterpret_cast<const float*>(b.building_spectrum.data());
  const double sign = mirrored ? -1.0 : 1.0;
  const int n = a.sig->samples;
  rotors r(alpha);
  double va[lanes] = {}, vb[lanes] = {};
  auto term = [&](const float* x, const float* z, std::size_t f, double re, double im) {
    const double xr = x[2 * f], xi = x[2 * f + 1], zr = z[2 * f], zi = z[2 * f + 1];
    const double pr = xr * zr + sign * xi * zi;
    const double pi = xr * zi - sign * xi * zr;
    return pr * re - pi * im;  // Re(P_f e^{i f alpha})
  };
  // Whole blocks of lanes at weight 2; then the last bins, whose rotors the recurrence has
  // reached, at their own weight; then bin 0 gives back its second copy.
  const std::size_t whole = half / lanes * lanes;
  for (std::size_t f0 = 0; f0 < whole; f0 += lanes) {
    for (std::size_t j = 0; j < lanes; ++j) {
      va[j] += term(ap, bp, f0 + j, r.re[j], r.im[j]);
      if constexpr (building) vb[j] += term(ab, bb, f0 + j, r.re[j], r.im[j]);
      const double next = r.re[j] * r.step_re - r.im[j] * r.step_im;
      r.im[j] = r.re[j] * r.step_im + r.im[j] * r.step_re;
      r.re[j] = next;
    }
  }
  double x = 0, y = 0;
  for (std::size_t j = 0; j < lanes; ++j) {
    x += va[j];
    y += vb[j];
  }
  x *= 2;
  y *= 2;
  for (std::size_t f = whole; f < half; ++f) {
    const double w = bin_weight(f, n);
    x += w * term(ap, bp, f, r.re[f - whole], r.im[f - whole]);
    if constexpr (building) y += w * term(ab, bb, f, r.re[f - whole], r.im[f - whole]);
  }
  if (whole > 0) {
    x -= term(ap, bp, 0, 1.0, 0.0);
    if constexpr (building) y -= term(ab, bb, 0, 1.0, 0.0);
  }
  return {x / n, y / n};
}

URBANDICT_ALIGN_CLONES
std::pair<double, double> channel_correlations(const prepared& a, const prepared& b, bool mirrored, bool building, double alpha) {
  return building ? channel_correlations_of<true>(a, b, mirrored, alpha) : channel_correlations_of<false>(a, b, mirrored, alpha);
}

peak_slope slope_at(const product_spectrum& p, turn alpha) {
  return correlation_slope(p.re.data(), p.im.data(), p.frequency.data(), p.bins, p.n, alpha);
}

double value_at(const product_spectrum& p, turn alpha) { return correlation_value(p.re.data(), p.im.data(), p.bins, p.n, alpha); }

// Newton stops once its step is below this (radians). Convergence is quadratic near the peak,
// so the angle is then much closer than that, and the distance (always evaluated at the angle
// returned) is off its minimum by a second-order amount. A finer tolerance only chases the
// rounding of the single-precision spectra: below about 1e-7 rad the sign of the slope is
// noise (at 1e-8, a quarter of the steps turned into bisections). 1e-6 rad moves a point 100 m
// from the centroid by 0.1 mm.
constexpr double newton_tolerance = 1e-6;

// A Newton step from a concave point below this (radians) is the last one: convergence is
// quadratic, so the point it reaches is within about c x step^2 of the peak (c = |X^(3) / 2 X''|,
// some tens per radian on real parcels), i.e. within the tolerance above, and a pass there
// that would only confirm it is not made. Only X is computed at that point, a cheaper pass.
constexpr double final_step = 1e-4;

// A peak of the correlation in [lo, hi], from `start`: Newton's method on the analytic
// derivatives, safeguarded by bisection on the sign of the slope (each pass gives the slope, so
// every point visited narrows a bracket [a, b] with X' >= 0 at a and X' <= 0 at b; a Newton
// step that would leave it, or a point where X is not concave, bisects it instead). Ends at a
// stationary point (a local maximum) or at an end of [lo, hi] when X climbs all the way there.
// Returns the last angle a pass was made at (once the next step would be below the tolerance,
// that angle is within it of the peak), so that X there is known: *at_start and *at_end are X
// at `start` and at the angle returned, which the first and the last pass computed anyway.
double refine_peak(const product_spectrum& p, double start, turn at, double lo, double hi, double* at_start, double* at_end) {
  double a = lo, b = hi, alpha = start;
  bool a_seen = false, b_seen = false;  // whether the slope is known at a, at b
  for (int i = 0;; ++i) {
    const peak_slope s = slope_at(p, at);
    if (i == 0) *at_start = s.value;
    *at_end = s.value;
    if (s.first > 0) {
      a = alpha;
      a_seen = true;
    } else if (s.first < 0) {
      b = alpha;
      b_seen = true;
    } else {
      return alpha;
    }
    // Climbing all the way to an end of [lo, hi]: the peak on it is that end.
    if ((a == hi && s.first > 0) || (b == lo && s.first < 0)) return alpha;
    double next = s.second < 0 ? alpha - s.first / s.second : NAN;
    const bool newton = next > a && next < b;
    if (!newton) {
      // Bisect, but first look at an end of [lo, hi] not seen yet: the peak may be there.
      next = s.first > 0 ? (b_seen ? 0.5 * (a + b) : b) : (a_seen ? 0.5 * (a + b) : a);
    }
    if (std::abs(next - alpha) < newton_tolerance || b - a < newton_tolerance || i == 59) return alpha;
    if (newton && std::abs(next - alpha) < final_step) {
      // The last step; should it not climb (rounding), the angle before it stands.
      const double there = value_at(p, at.by(next - alpha, next));
      if (!(there >= s.value)) return alpha;
      *at_end = there;
      return next;
    }
    at = at.by(next - alpha, next);
    alpha = next;
  }
}

// What std::max_element finds (the first of the largest values), with the maximum taken in
// `lanes` independent lanes first: its one chain of compare-and-branch over the K values was a
// twentieth of a comparison.
URBANDICT_ALIGN_CLONES
int first_largest(const float* v, std::size_t n) {
  float largest = n > 0 ? v[0] : 0.0f;
  std::size_t i = 0;
  if (n >= lanes) {
    float lane[lanes];
    for (std::size_t j = 0; j < lanes; ++j) lane[j] = v[j];
    for (i = lanes; i + lanes <= n; i += lanes)
      for (std::size_t j = 0; j < lanes; ++j) lane[j] = std::max(lane[j], v[i + j]);
    for (std::size_t j = 0; j < lanes; ++j) largest = std::max(largest, lane[j]);
  }
  for (; i < n; ++i) largest = std::max(largest, v[i]);
  for (i = 0; i < n; ++i)
    if (!(v[i] < largest)) return static_cast<int>(i);
  return 0;
}

// e^{i s 2 pi / K} for the K steps of the search, where every refinement starts: the same
// numbers as turn::of(s x step), made once per thread and K.
const std::vector<turn>& step_turns(int k) {
  // Safe per thread: a pure function of k, rebuilt whenever k changes; no run's data in it.
  thread_local std::vector<turn> turns;
  if (turns.size() != static_cast<std::size_t>(k)) {
    const double step = 2 * M_PI / k;
    turns.resize(static_cast<std::size_t>(k));
    for (int i = 0; i < k; ++i) turns[static_cast<std::size_t>(i)] = turn::of(i * step);
  }
  return turns;
}

double height_difference(const signature& a, const signature& b) {
  if (!a.height_m && !b.height_m) return 0.0;
  return std::abs(a.height_m.value_or(0.0) - b.height_m.value_or(0.0));
}

double scale_of(const prepared& a, const prepared& b, const compare_options& o) {
  if (o.units == error_units::metres) return 1.0;
  const double mean = 0.5 * (a.sig->mean_radius + b.sig->mean_radius);
  return mean > 0 ? 1.0 / mean : 1.0;
}

// The largest weighted radial deviation at rotation alpha, at B's N ray angles (from the
// spectra: a prepared structure keeps no rays).
double max_deviation(const prepared& a, const prepared& b, const compare_options& o, bool mirrored, double alpha) {
  // Safe per thread: refilled by residual_rays on every call, no state across calls.
  thread_local std::vector<float> parcel, building;
  residual_rays(a, b, alpha, mirrored, parcel, building);
  double worst = 0;
  for (std::size_t j = 0; j < parcel.size(); ++j) {
    const double dp = parcel[j], db = building[j];
    worst = std::max(worst, std::sqrt(o.parcel_weight * dp * dp + o.building_weight * db * db));
  }
  return worst;
}

comparison compare_ordered(const prepared& a, const prepared& b, const compare_options& o) {
  const int k = a.sig->angles, n = a.sig->samples;
  if (b.sig->angles != k || b.sig->samples != n) throw std::invalid_argument("signatures of different K or oversampling cannot be compared");
  comparison best;
  best.distance = INFINITY;
  product_spectrum& p = workspace(a.parcel_spectrum.size(), n);
  // Safe per thread: resized and refilled on every call before they are read, no state across calls.
  thread_local std::vector<kiss_fft_cpx> low;
  thread_local std::vector<float> correlation;
  low.resize(static_cast<std::size_t>(k / 2 + 1));
  correlation.resize(static_cast<std::size_t>(k));
  for (const bool mirrored : {false, true}) {
    if (mirrored && !o.mirror) break;
    fill_products(p, a, b, o, mirrored);
    // All K rotations at once: the inverse K-point FFT of the product's low frequencies
    // (|f| <= K/2), the correlation of the signatures' band-limited parts. The products carry
    // the bins' weights (2 but at bins 0 and N/2), the inverse transform its own.
    for (std::size_t f = 0; f < low.size(); ++f) {
      const double w = bin_weight(f, n) == 1.0 ? 1.0 : 0.5;
      low[f] = {static_cast<float>(w * p.re[f]), static_cast<float>(w * p.im[f])};
    }
    kiss_fftri(fft_plan(k, true), low.data(), correlation.data());
    auto peak = first_largest(correlation.data(), correlation.size());
    const bool with_image = o.image_weight > 0 && a.image != nullptr && b.image != nullptr;
    std::vector<std::optional<double>> image_at;
    if (with_image) {
      // The image term joins the search: at each of the K rotations, the geometric distance
      // the correlation gives plus the weighted image term; the geometry then refines the angle.
      const double energy = o.parcel_weight * (a.parcel_energy + b.parcel_energy) + o.building_weight * (a.building_energy + b.building_energy);
      double best_total = INFINITY;
      image_at.resize(static_cast<std::size_t>(k));
      for (int shift = 0; shift < k; ++shift) {
        image_at[static_cast<std::size_t>(shift)] = image_dissimilarity(*a.image, *b.image, shift, mirrored);
        const double squared = std::max(0.0, (energy - 2.0 * correlation[static_cast<std::size_t>(shift)] / n) / n);
        const double total = std::sqrt(squared) * scale_of(a, b, o) + o.image_weight * image_at[static_cast<std::size_t>(shift)].value_or(0.0);
        if (total < best_total) {
          best_total = total;
          peak = shift;
        }
      }
    }
    // Refine around the peak to a continuous angle, in double, with every frequency. Newton
    // starts from the searched step itself, so its first pass also gives the correlation there.
    const double step = 2 * M_PI / k;
    double at_peak = 0, at_alpha = 0;
    double alpha = refine_peak(p, peak * step, step_turns(k)[static_cast<std::size_t>(peak)], (peak - 1.0) * step, (peak + 1.0) * step, &at_peak, &at_alpha);
    // Never worse than the search's own best rotation (batch.hpp's upper bound relies on it).
    if (at_peak > at_alpha) {
      alpha = peak * step;
      at_alpha = at_peak;
    }
    // The correlation of each channel at that angle, from which the distance is taken: the
    // distance returned is the true one at the rotation returned. With the parcel channel
    // alone, the refinement's own sum is its correlation times its weight (a pass saved, a
    // fifth of a comparison); with both, each channel is summed from the spectra.
    double parcel_x = 0, building_x = 0;
    if (skips_building(a, b, o) && o.parcel_weight > 0) parcel_x = at_alpha / o.parcel_weight;
    else std::tie(parcel_x, building_x) = channel_correlations(a, b, mirrored, !skips_building(a, b, o), alpha);
    const double parcel_sq = std::max(0.0, (a.parcel_energy + b.parcel_energy - 2 * parcel_x) / n);
    const double building_sq = std::max(0.0, (a.building_energy + b.building_energy - 2 * building_x) / n);
    double geometric = std::sqrt(o.parcel_weight * parcel_sq + o.building_weight * building_sq);
    if (o.norm == error_norm::max) geometric = max_deviation(a, b, o, mirrored, alpha);
    const double scale = scale_of(a, b, o);
    const double height = o.height_weight * height_difference(*a.sig, *b.sig);
    std::optional<double> image;
    if (with_image) image = image_at[static_cast<std::size_t>(((static_cast<long long>(std::lround(alpha / step)) % k) + k) % k)];
    const double distance = geometric * scale + height + o.image_weight * image.value_or(0.0);
    if (distance < best.distance) {
      best.distance = distance;
      best.mirrored = mirrored;
      double degrees = std::fmod(alpha * 180.0 / M_PI, 360.0);
      if (degrees < 0) degrees += 360.0;
      best.rotation_deg = degrees;
      best.parcel_term = std::sqrt(parcel_sq) * scale;
      best.building_term = std::sqrt(building_sq) * scale;
      best.height_term = height;
      best.image_term = image;
    }
  }
  return best;
}

}  // namespace

comparison compare(const prepared& a, const prepared& b, const compare_options& o) {
  // Symmetric by construction: the pair is always searched in the same order, so d(A,B) and
  // d(B,A) are the same number, not two runs of a search that may stop a hair apart.
  if (a.sig->structure_id <= b.sig->structure_id) return compare_ordered(a, b, o);
  comparison c = compare_ordered(b, a, o);
  // B = R(phi) A  gives  A = R(-phi) B; and B = R(phi) M A gives A = R(phi) M B, since
  // M R(-phi) = R(phi) M: a mirrored alignment keeps its angle.
  if (!c.mirrored && c.rotation_deg != 0) c.rotation_deg = 360.0 - c.rotation_deg;
  return c;
}

double spectral_lower_bound(const prepared& a, const prepared& b, const compare_options& o) {
  const int n = a.sig->samples;
  const std::size_t bins = a.parcel_spectrum.size();
  // Each channel's sum over the bins at weight 2, in the vectorised kernels of batch.cpp (one
  // scalar loop with a bin test, its additions in one chain, was a sixth of the dictionary's
  // queue, which bounds every pair it offers); then the bins that count once (0 and N/2) give
  // back their second copy. A channel absent on one side is the other's magnitudes against zero.
  const std::complex<float>* pa = a.parcel_spectrum.data();
  const std::complex<float>* pb = b.parcel_spectrum.data();
  const std::complex<float>* ba = a.building_spectrum.empty() ? nullptr : a.building_spectrum.data();
  const std::complex<float>* bb = b.building_spectrum.empty() ? nullptr : b.building_spectrum.data();
  const double parcel = magnitude_squared_difference(pa, pb, bins);
  const double building = ba && bb ? magnitude_squared_difference(ba, bb, bins) : ba ? magnitude_sum_of_squares(ba, bins) : bb ? magnitude_sum_of_squares(bb, bins) : 0.0;
  double sum = 2.0 * (o.parcel_weight * parcel + o.building_weight * building);
  auto count_once = [&](std::size_t f) {
    const double dp = magnitude(pa[f]) - magnitude(pb[f]);
    const double db = magnitude(a.building_bin(f)) - magnitude(b.building_bin(f));
    sum -= o.parcel_weight * dp * dp + o.building_weight * db * db;
  };
  if (bins > 0) count_once(0);
  const auto nyquist = static_cast<std::size_t>(n / 2);
  if (n % 2 == 0 && nyquist > 0 && nyquist < bins) count_once(nyquist);
  sum = std::max(0.0, sum);
  // compare() works on these same float bins; the magnitudes are taken from them in double and
  // summed in double, so the bound is off the exact distance between magnitude spectra by
  // rounding of order 1e-16 of |m|^2 = n x (weighted energy) (Parseval). Taking off 4u of the
  // norms (u = 2^-24, room to spare) keeps it below the exact distance.
  const double norm_a = std::sqrt(n * (o.parcel_weight * a.parcel_energy + o.building_weight * a.building_energy));
  const double norm_b = std::sqrt(n * (o.parcel_weight * b.parcel_energy + o.building_weight * b.building_energy));
  constexpr double rounding = 4.0 / 16777216.0;
  const double rms = std::max(0.0, std::sqrt(sum) - rounding * (norm_a + norm_b)) / n;
  return rms * scale_of(a, b, o) + o.height_weight * height_difference(*a.sig, *b.sig);
}

}  // namespace urbandict::similarity
