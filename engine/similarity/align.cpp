#include "similarity/align.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>

#include <kissfft/kiss_fftr.h>

#include "similarity/image_signature.hpp"

namespace urbandict::similarity {
namespace {

using cpx = std::complex<double>;

// KISS FFT plans, one per size and direction and per thread: kiss_fftr and kiss_fftri keep
// their scratch buffers inside the plan, so a plan shared by two threads would let two
// comparisons overwrite each other's work.
kiss_fftr_cfg plan(int n, bool inverse) {
  thread_local std::vector<std::pair<std::pair<int, bool>, std::unique_ptr<void, void (*)(void*)>>> plans;
  for (const auto& [key, cfg] : plans)
    if (key.first == n && key.second == inverse) return static_cast<kiss_fftr_cfg>(cfg.get());
  kiss_fftr_cfg cfg = kiss_fftr_alloc(n, inverse ? 1 : 0, nullptr, nullptr);
  if (cfg == nullptr) throw std::invalid_argument("KISS FFT cannot transform " + std::to_string(n) + " points (K must be even)");
  plans.emplace_back(std::make_pair(n, inverse), std::unique_ptr<void, void (*)(void*)>(cfg, &kiss_fftr_free));
  return cfg;
}

std::vector<cpx> spectrum(const std::vector<float>& samples) {
  const int n = static_cast<int>(samples.size());
  std::vector<kiss_fft_cpx> out(static_cast<std::size_t>(n / 2 + 1));
  kiss_fftr(plan(n, false), samples.data(), out.data());
  std::vector<cpx> s(out.size());
  for (std::size_t i = 0; i < out.size(); ++i) s[i] = cpx(out[i].r, out[i].i);
  return s;
}

// Sum of squares of the samples, by Parseval from the half spectrum, so that distances and
// the lower bound rest on the same (single-precision) spectra and the bound holds exactly.
double parseval_energy(const std::vector<cpx>& spectrum, int n) {
  double e = 0;
  for (std::size_t f = 0; f < spectrum.size(); ++f) {
    const bool edge = f == 0 || (n % 2 == 0 && static_cast<int>(f) == n / 2);
    e += (edge ? 1.0 : 2.0) * std::norm(spectrum[f]);
  }
  return e / n;
}

// Cross-correlation sum_j a_j b(theta_j + alpha) at a continuous rotation alpha (radians),
// from the product spectrum C_f = conj(A_f) B_f (or A_f B_f for the mirror) of the N rays: the
// trigonometric interpolation of the sampled correlation.
double correlation_at(const std::vector<cpx>& c, int n, double alpha) {
  // e^{i f alpha} by recurrence: one sin/cos per call instead of one per frequency.
  const cpx turn(std::cos(alpha), std::sin(alpha));
  cpx rotor = turn;
  double x = c[0].real();
  for (std::size_t f = 1; f < c.size(); ++f, rotor *= turn) {
    const bool nyquist = n % 2 == 0 && static_cast<int>(f) == n / 2;
    x += nyquist ? c[f].real() * rotor.real() : 2 * (c[f] * rotor).real();
  }
  return x / n;
}

// The first and second derivatives of correlation_at with respect to alpha.
std::pair<double, double> correlation_slope(const std::vector<cpx>& c, int n, double alpha) {
  const cpx turn(std::cos(alpha), std::sin(alpha));
  cpx rotor = turn;
  double d1 = 0, d2 = 0;
  for (std::size_t f = 1; f < c.size(); ++f, rotor *= turn) {
    const double fd = static_cast<double>(f);
    const bool nyquist = n % 2 == 0 && static_cast<int>(f) == n / 2;
    const cpx v = c[f] * rotor;
    const double weight = nyquist ? 1.0 : 2.0;
    d1 += weight * fd * -v.imag();
    d2 += weight * fd * fd * -v.real();
  }
  return {d1 / n, d2 / n};
}

// The rotation in [lo, hi] maximising the correlation, from `start`: Newton's method on the
// analytic derivatives (a few steps, since the correlation is smooth near its peak), falling
// back to a golden-section search when a step leaves the bracket or climbs the wrong way.
template <class F>
double golden_minimum(F&& f, double lo, double hi);

double refine_peak(const std::vector<cpx>& c, int n, double start, double lo, double hi) {
  double alpha = start;
  for (int i = 0; i < 8; ++i) {
    const auto [d1, d2] = correlation_slope(c, n, alpha);
    if (!(d2 < 0)) break;  // not concave here: let the bracketing search decide
    const double next = alpha - d1 / d2;
    if (!(next >= lo && next <= hi)) break;
    if (std::abs(next - alpha) < 1e-10) return next;
    alpha = next;
    if (i == 7) return alpha;
  }
  return golden_minimum([&](double a) { return -correlation_at(c, n, a); }, lo, hi);
}

struct channel_product {
  std::vector<cpx> parcel, building, combined;
};

channel_product products(const prepared& a, const prepared& b, const compare_options& o, bool mirrored) {
  channel_product p;
  const std::size_t bins = a.parcel_spectrum.size();
  p.parcel.resize(bins);
  p.building.resize(bins);
  p.combined.resize(bins);
  for (std::size_t f = 0; f < bins; ++f) {
    // Mirroring A (theta -> -theta) conjugates its spectrum.
    const cpx ap = mirrored ? a.parcel_spectrum[f] : std::conj(a.parcel_spectrum[f]);
    const cpx ab = mirrored ? a.building_spectrum[f] : std::conj(a.building_spectrum[f]);
    p.parcel[f] = ap * b.parcel_spectrum[f];
    p.building[f] = ab * b.building_spectrum[f];
    p.combined[f] = o.parcel_weight * p.parcel[f] + o.building_weight * p.building[f];
  }
  return p;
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

// Golden-section search for the minimum of f on [lo, hi]; f is smooth and unimodal there.
template <class F>
double golden_minimum(F&& f, double lo, double hi) {
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
  double f1 = f(x1), f2 = f(x2);
  for (int i = 0; i < 40 && hi - lo > 1e-7; ++i) {
    if (f1 < f2) {
      hi = x2; x2 = x1; f2 = f1; x1 = hi - g * (hi - lo); f1 = f(x1);
    } else {
      lo = x1; x1 = x2; f1 = f2; x2 = lo + g * (hi - lo); f2 = f(x2);
    }
  }
  return f1 < f2 ? x1 : x2;
}

// The largest weighted radial deviation at rotation alpha: B's dense rays are interpolated
// linearly at theta_j + alpha (they are N = K x oversample apart, so linear is close enough).
double max_deviation(const prepared& a, const prepared& b, const compare_options& o, bool mirrored, double alpha) {
  const int n = a.sig->samples;
  const double step = 2 * M_PI / n;
  auto at = [&](const std::vector<float>& r, double position) {
    double whole = std::floor(position);
    const double frac = position - whole;
    const auto i0 = static_cast<std::size_t>(((static_cast<long long>(whole) % n) + n) % n);
    const auto i1 = (i0 + 1) % static_cast<std::size_t>(n);
    return r[i0] * (1 - frac) + r[i1] * frac;
  };
  double worst = 0;
  for (int j = 0; j < n; ++j) {
    const auto ja = static_cast<std::size_t>(mirrored ? (n - j) % n : j);
    const double position = j + alpha / step;
    const double dp = a.sig->parcel_radius[ja] - at(b.sig->parcel_radius, position);
    const double db = a.sig->building_radius[ja] - at(b.sig->building_radius, position);
    worst = std::max(worst, std::sqrt(o.parcel_weight * dp * dp + o.building_weight * db * db));
  }
  return worst;
}

}  // namespace

prepared prepare(const signature& sig) {
  prepared p;
  p.sig = &sig;
  p.parcel_spectrum = spectrum(sig.parcel_radius);
  p.building_spectrum = spectrum(sig.building_radius);
  for (const auto& v : p.parcel_spectrum) p.parcel_magnitude.push_back(std::abs(v));
  for (const auto& v : p.building_spectrum) p.building_magnitude.push_back(std::abs(v));
  p.parcel_energy = parseval_energy(p.parcel_spectrum, sig.samples);
  p.building_energy = parseval_energy(p.building_spectrum, sig.samples);
  return p;
}

namespace {

comparison compare_ordered(const prepared& a, const prepared& b, const compare_options& o) {
  const int k = a.sig->angles, n = a.sig->samples;
  if (b.sig->angles != k || b.sig->samples != n) throw std::invalid_argument("signatures of different K or oversampling cannot be compared");
  comparison best;
  best.distance = INFINITY;
  std::vector<kiss_fft_cpx> low(static_cast<std::size_t>(k / 2 + 1));
  std::vector<float> correlation(static_cast<std::size_t>(k));
  for (const bool mirrored : {false, true}) {
    if (mirrored && !o.mirror) break;
    const channel_product p = products(a, b, o, mirrored);
    // All K rotations at once: the inverse K-point FFT of the product's low frequencies
    // (|f| <= K/2), the correlation of the signatures' band-limited parts.
    for (std::size_t f = 0; f < low.size(); ++f) low[f] = {static_cast<float>(p.combined[f].real()), static_cast<float>(p.combined[f].imag())};
    kiss_fftri(plan(k, true), low.data(), correlation.data());
    auto peak = static_cast<int>(std::max_element(correlation.begin(), correlation.end()) - correlation.begin());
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
    // Refine around the peak to a continuous angle, in double, with every frequency.
    const double step = 2 * M_PI / k;
    // Start from the parabola through the peak and its neighbours.
    const double left = correlation[static_cast<std::size_t>((peak + k - 1) % k)];
    const double centre = correlation[static_cast<std::size_t>(peak)];
    const double right = correlation[static_cast<std::size_t>((peak + 1) % k)];
    const double curvature = left - 2 * centre + right;
    const double offset = curvature < 0 ? std::clamp(0.5 * (left - right) / curvature, -0.5, 0.5) : 0.0;
    double alpha = refine_peak(p.combined, n, (peak + offset) * step, (peak - 1.0) * step, (peak + 1.0) * step);
    // Never worse than the search's own best rotation (batch.hpp's upper bound relies on it).
    if (correlation_at(p.combined, n, peak * step) > correlation_at(p.combined, n, alpha)) alpha = peak * step;
    const double parcel_sq = std::max(0.0, (a.parcel_energy + b.parcel_energy - 2 * correlation_at(p.parcel, n, alpha)) / n);
    const double building_sq = std::max(0.0, (a.building_energy + b.building_energy - 2 * correlation_at(p.building, n, alpha)) / n);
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
  double sum = 0;
  for (std::size_t f = 0; f < a.parcel_spectrum.size(); ++f) {
    const bool edge = f == 0 || (n % 2 == 0 && static_cast<int>(f) == n / 2);
    const double dp = a.parcel_magnitude[f] - b.parcel_magnitude[f];
    const double db = a.building_magnitude[f] - b.building_magnitude[f];
    sum += (edge ? 1.0 : 2.0) * (o.parcel_weight * dp * dp + o.building_weight * db * db);
  }
  const double rms = std::sqrt(sum) / n;
  return rms * scale_of(a, b, o) + o.height_weight * height_difference(*a.sig, *b.sig);
}

}  // namespace urbandict::similarity
