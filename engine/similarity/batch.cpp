#include "similarity/batch.hpp"

#include <algorithm>
#include <cmath>

namespace urbandict::similarity {
namespace {

constexpr std::size_t block = 64;  // candidates per pass: the accumulators stay in registers/L1

// The weighted energy of the N rays that the coarse search cannot see: every bin above K/2,
// and the second copy of bin K/2 (an interior bin of the N-point spectrum, which the K-point
// inverse transform counts once). It bounds the correlation the refinement can still add.
double unseen_energy(const prepared& p, std::size_t bins, const compare_options& o) {
  const int n = p.sig->samples;
  double seen = 0;
  for (std::size_t f = 0; f < bins; ++f) {
    const double power = o.parcel_weight * std::norm(std::complex<double>(p.parcel_spectrum[f])) +
                          o.building_weight * std::norm(std::complex<double>(p.building_bin(f)));
    seen += (f == 0 ? 1.0 : 2.0) * power;
    if (f == bins - 1) seen -= power;  // one copy of bin K/2 is seen
  }
  const double total = o.parcel_weight * p.parcel_energy + o.building_weight * p.building_energy;
  return std::max(0.0, total - seen / n);
}

}  // namespace

spectrum_batch make_batch(const std::vector<prepared>& all, const compare_options& o) {
  spectrum_batch b;
  if (all.empty()) return b;
  b.angles = all.front().sig->angles;
  b.samples = all.front().sig->samples;
  b.size = all.size();
  b.stride = (all.size() + 15) / 16 * 16;
  const std::size_t bins = static_cast<std::size_t>(b.angles / 2 + 1);
  for (auto* v : {&b.parcel_re, &b.parcel_im, &b.building_re, &b.building_im}) v->assign(bins * b.stride, 0.0f);
  b.energy.assign(b.stride, 0.0f);
  b.high_energy.assign(b.stride, 0.0f);
  b.mean_radius.assign(b.stride, 0.0f);
  for (std::size_t m = 0; m < all.size(); ++m) {
    const prepared& p = all[m];
    for (std::size_t f = 0; f < bins; ++f) {
      b.parcel_re[f * b.stride + m] = static_cast<float>(p.parcel_spectrum[f].real());
      b.parcel_im[f * b.stride + m] = static_cast<float>(p.parcel_spectrum[f].imag());
      b.building_re[f * b.stride + m] = p.building_bin(f).real();
      b.building_im[f * b.stride + m] = p.building_bin(f).imag();
    }
    b.energy[m] = static_cast<float>(o.parcel_weight * p.parcel_energy + o.building_weight * p.building_energy);
    b.high_energy[m] = static_cast<float>(unseen_energy(p, bins, o));
    b.mean_radius[m] = static_cast<float>(p.sig->mean_radius);
  }
  // Twiddles of the K-point inverse transform, cos and sin of 2 pi f s / K; the half spectrum
  // counts twice but for bins 0 and K/2.
  const auto k = static_cast<std::size_t>(b.angles);
  b.cos_fs.resize(bins * k);
  b.sin_fs.resize(bins * k);
  for (std::size_t f = 0; f < bins; ++f)
    for (std::size_t s = 0; s < k; ++s) {
      const double phase = 2 * M_PI * static_cast<double>(f * s) / static_cast<double>(k);
      const double weight = (f == 0 || f == bins - 1) ? 1.0 : 2.0;
      b.cos_fs[f * k + s] = static_cast<float>(weight * std::cos(phase));
      b.sin_fs[f * k + s] = static_cast<float>(weight * std::sin(phase));
    }
  return b;
}

// The kernel: for AVX-512, AVX2 and plain x86-64, chosen when the library loads. Sanitizer
// builds keep one plain version: the clones' resolver runs while the program is being
// relocated, before a sanitizer's runtime is up, and an instrumented resolver crashes there.
#if defined(URBANDICT_SANITIZED) || defined(__SANITIZE_THREAD__) || defined(__SANITIZE_ADDRESS__)
#define URBANDICT_KERNEL_CLONES
#else
#define URBANDICT_KERNEL_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#endif

URBANDICT_KERNEL_CLONES
void coarse_compare(const prepared& query, const spectrum_batch& b, std::size_t first, std::size_t last,
                    const compare_options& o, coarse_result* out) {
  const int k = b.angles, n = b.samples;
  const std::size_t bins = static_cast<std::size_t>(k / 2 + 1);
  const float* cos_fs = b.cos_fs.data();
  const float* sin_fs = b.sin_fs.data();
  std::vector<float> qpr(bins), qpi(bins), qbr(bins), qbi(bins);
  for (std::size_t f = 0; f < bins; ++f) {
    qpr[f] = static_cast<float>(o.parcel_weight * query.parcel_spectrum[f].real());
    qpi[f] = static_cast<float>(o.parcel_weight * query.parcel_spectrum[f].imag());
    qbr[f] = static_cast<float>(o.building_weight * query.building_bin(f).real());
    qbi[f] = static_cast<float>(o.building_weight * query.building_bin(f).imag());
  }
  const float query_energy = static_cast<float>(o.parcel_weight * query.parcel_energy + o.building_weight * query.building_energy);
  const float query_high = static_cast<float>(unseen_energy(query, bins, o));

  alignas(64) float pr[33 * block], pi[33 * block];
  std::vector<float> pr_big, pi_big;
  float* prp = pr;
  float* pip = pi;
  if (bins > 33) {
    pr_big.resize(bins * block);
    pi_big.resize(bins * block);
    prp = pr_big.data();
    pip = pi_big.data();
  }
  alignas(64) float acc[block], best[block];
  alignas(64) int best_shift[block];
  alignas(64) bool best_mirrored[block] = {};
  alignas(64) float unmirrored_best[block];
  for (std::size_t start = first; start < last; start += block) {
    const std::size_t count = std::min(block, last - start);
    for (std::size_t m = 0; m < block; ++m) best[m] = -INFINITY;
    // Pass 0 is Q as it is, pass 1 (with mirror) Q mirrored, whose spectrum is conj(Q).
    for (int pass = 0; pass < (o.mirror ? 2 : 1); ++pass) {
    const float sign = pass == 0 ? 1.0f : -1.0f;
    // What the mirror pass improves on is the mirror's; the hot loop itself stays as it was.
    if (pass == 1) std::copy(best, best + block, unmirrored_best);
    // Product spectrum conj(Q) C (Q C for the mirror), both channels summed, for this block.
    for (std::size_t f = 0; f < bins; ++f) {
      const float* cpr = &b.parcel_re[f * b.stride + start];
      const float* cpi = &b.parcel_im[f * b.stride + start];
      const float* cbr = &b.building_re[f * b.stride + start];
      const float* cbi = &b.building_im[f * b.stride + start];
      float* r = prp + f * block;
      float* i = pip + f * block;
      const float pi_f = sign * qpi[f], bi_f = sign * qbi[f];
      for (std::size_t m = 0; m < count; ++m) {
        r[m] = qpr[f] * cpr[m] + pi_f * cpi[m] + qbr[f] * cbr[m] + bi_f * cbi[m];
        i[m] = qpr[f] * cpi[m] - pi_f * cpr[m] + qbr[f] * cbi[m] - bi_f * cbr[m];
      }
    }
    // Rotations s and K - s share their terms: cos(2 pi f (K - s) / K) = cos(2 pi f s / K)
    // and the sine changes sign, so X(s) = C - S and X(K - s) = C + S with C and S summed once.
    auto keep = [&](const float* x, int shift) {
      for (std::size_t m = 0; m < block; ++m)
        if (x[m] > best[m]) {
          best[m] = x[m];
          best_shift[m] = shift;
        }
    };
    alignas(64) float cos_part[block], sin_part[block], pair[block];
    for (int s = 0; s <= k / 2; ++s) {
      for (std::size_t m = 0; m < block; ++m) cos_part[m] = sin_part[m] = 0.0f;
      for (std::size_t f = 0; f < bins; ++f) {
        const float c = cos_fs[f * static_cast<std::size_t>(k) + static_cast<std::size_t>(s)];
        const float sn = sin_fs[f * static_cast<std::size_t>(k) + static_cast<std::size_t>(s)];
        const float* r = prp + f * block;
        const float* i = pip + f * block;
        for (std::size_t m = 0; m < block; ++m) {
          cos_part[m] += c * r[m];
          sin_part[m] += sn * i[m];
        }
      }
      for (std::size_t m = 0; m < block; ++m) acc[m] = cos_part[m] - sin_part[m];
      keep(acc, s);
      if (s != 0 && s != k / 2) {
        for (std::size_t m = 0; m < block; ++m) pair[m] = cos_part[m] + sin_part[m];
        keep(pair, k - s);
      }
    }
    }  // passes
    for (std::size_t m = 0; m < block; ++m) best_mirrored[m] = o.mirror && best[m] > unmirrored_best[m];
    for (std::size_t m = 0; m < count; ++m) {
      const std::size_t c = start + m;
      const float fn = static_cast<float>(n);
      // With every ray's energy but only the low frequencies' correlation: the exact squared
      // distance at this rotation plus 2 X_high / N, and |X_high| <= sqrt(Eh_q Eh_c)
      // (Cauchy-Schwarz); a relative margin covers the single-precision arithmetic.
      const float full = std::max(0.0f, (query_energy + b.energy[c] - 2.0f * best[m] / fn) / fn);
      const float slack = 2.0f * std::sqrt(query_high * b.high_energy[c]) / fn;
      const float margin = 1e-5f * (query_energy + b.energy[c]) / fn;
      // The band-limited distance: the signatures' low frequencies only, as K samples see them.
      const float low = std::max(0.0f, full - (query_high + b.high_energy[c]) / fn);
      out[c - first].distance = std::sqrt(low);
      out[c - first].upper_bound = std::sqrt(full + slack + margin);
      out[c - first].shift = best_shift[m];
      out[c - first].mirrored = best_mirrored[m];
    }
  }
}

namespace {

constexpr std::size_t lanes = 8;

template <class T>
inline double squared_difference_of(const T* a, const T* b, std::size_t n) {
  double acc[lanes] = {};
  std::size_t i = 0;
  for (; i + lanes <= n; i += lanes)
    for (std::size_t j = 0; j < lanes; ++j) {
      const double x = static_cast<double>(a[i + j]) - static_cast<double>(b[i + j]);
      acc[j] += x * x;
    }
  double sum = 0;
  for (std::size_t j = 0; j < lanes; ++j) sum += acc[j];
  for (; i < n; ++i) {
    const double x = static_cast<double>(a[i]) - static_cast<double>(b[i]);
    sum += x * x;
  }
  return sum;
}

}  // namespace

URBANDICT_KERNEL_CLONES
double squared_difference(const float* a, const float* b, std::size_t n) { return squared_difference_of(a, b, n); }

URBANDICT_KERNEL_CLONES
double squared_difference(const double* a, const double* b, std::size_t n) { return squared_difference_of(a, b, n); }

URBANDICT_KERNEL_CLONES
double sum_of_squares(const float* a, std::size_t n) {
  double acc[lanes] = {};
  std::size_t i = 0;
  for (; i + lanes <= n; i += lanes)
    for (std::size_t j = 0; j < lanes; ++j) acc[j] += static_cast<double>(a[i + j]) * static_cast<double>(a[i + j]);
  double sum = 0;
  for (std::size_t j = 0; j < lanes; ++j) sum += acc[j];
  for (; i < n; ++i) sum += static_cast<double>(a[i]) * static_cast<double>(a[i]);
  return sum;
}

URBANDICT_KERNEL_CLONES
double magnitude_squared_difference(const std::complex<float>* a_bins, const std::complex<float>* b_bins, std::size_t n) {
  // As interleaved floats (real, imaginary), the layout of std::complex<float>, so the loop
  // vectorises; the square roots too, this file being built without errno for them.
  const float* a = reinterpret_cast<const float*>(a_bins);
  const float* b = reinterpret_cast<const float*>(b_bins);
  auto term = [&](std::size_t f) {
    const double ar = a[2 * f], ai = a[2 * f + 1], br = b[2 * f], bi = b[2 * f + 1];
    const double x = std::sqrt(ar * ar + ai * ai) - std::sqrt(br * br + bi * bi);
    return x * x;
  };
  double acc[lanes] = {};
  std::size_t i = 0;
  for (; i + lanes <= n; i += lanes)
    for (std::size_t j = 0; j < lanes; ++j) acc[j] += term(i + j);
  double sum = 0;
  for (std::size_t j = 0; j < lanes; ++j) sum += acc[j];
  for (; i < n; ++i) sum += term(i);
  return sum;
}

URBANDICT_KERNEL_CLONES
double magnitude_sum_of_squares(const std::complex<float>* a_bins, std::size_t n) { return sum_of_squares(reinterpret_cast<const float*>(a_bins), 2 * n); }

URBANDICT_KERNEL_CLONES
void leaf_squared_differences(const double* query_prefix, const float* query_tail, const double* prefixes, const float* tails,
                              std::size_t count, std::size_t prefix_n, std::size_t prefix_stride, std::size_t tail_n, double* prefix_sums,
                              double* full_sums) {
  for (std::size_t c = 0; c < count; ++c) {
    prefix_sums[c] = squared_difference_of(query_prefix, prefixes + c * prefix_stride, prefix_n);
    full_sums[c] = prefix_sums[c] + squared_difference_of(query_tail, tails + c * tail_n, tail_n);
  }
}

URBANDICT_KERNEL_CLONES
double squared_distance_to_box(const double* q, const double* lo, const double* hi, std::size_t n) {
  double acc[lanes] = {};
  std::size_t i = 0;
  for (; i + lanes <= n; i += lanes)
    for (std::size_t j = 0; j < lanes; ++j) {
      const double below = lo[i + j] - q[i + j], above = q[i + j] - hi[i + j];
      const double out = std::max(0.0, std::max(below, above));
      acc[j] += out * out;
    }
  double sum = 0;
  for (std::size_t j = 0; j < lanes; ++j) sum += acc[j];
  for (; i < n; ++i) {
    const double out = std::max(0.0, std::max(lo[i] - q[i], q[i] - hi[i]));
    sum += out * out;
  }
  return sum;
}

}  // namespace urbandict::similarity
