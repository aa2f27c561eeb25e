#pragma once
// One structure against a batch of candidates, K rotations each, in float lanes: the spectra
// of the candidates are laid out structure-of-arrays (bin-major, candidate-minor), so the
// correlation at each of the K rotations is a run of fused multiply-adds across candidates
// that the compiler vectorises. This is the rotation search of compare() without its
// refinement: it returns, for every candidate, the best of the K rotations (the coarse
// distance) and an upper bound of the exact aligned distance, which lets the callers accept
// pairs within a threshold, or seed a k-nearest search, without refining every pair.
#include <cmath>
#include <complex>
#include <cstdint>
#include <vector>

#include "similarity/align.hpp"

namespace urbandict::similarity {

// The low-frequency spectra (bins 0..K/2) of many prepared signatures, candidate-minor.
struct spectrum_batch {
  int angles = 0;                  // K
  int samples = 0;                 // N
  std::size_t size = 0;            // candidates
  std::size_t stride = 0;          // size rounded up to a multiple of 16
  std::vector<float> parcel_re, parcel_im, building_re, building_im;  // (K/2+1) x stride
  std::vector<float> energy;       // weighted sum of squares of all N rays, per candidate
  std::vector<float> high_energy;  // energy above bin K/2, per candidate (for the upper bound)
  std::vector<float> mean_radius;
  std::vector<float> cos_fs, sin_fs;  // twiddles of the K-point inverse transform, (K/2+1) x K, doubled inside
};

// Lays out `all` (in that order) for the weights of `options`.
spectrum_batch make_batch(const std::vector<prepared>& all, const compare_options& options);

struct coarse_result {
  float distance = 0;     // the best band-limited distance (frequencies up to K/2) over the K rotations
  float upper_bound = 0;  // compare().distance (RMS norm, no height, metres) never exceeds it
  int shift = 0;          // the best of the K rotations
  bool mirrored = false;  // found on the mirror image of the query (only with options.mirror)
};

// `query` against candidates [first, last) of `batch`, RMS norm, metres, geometry only; the
// mirror image of the query too when options.mirror. `out` receives last - first results.
void coarse_compare(const prepared& query, const spectrum_batch& batch, std::size_t first, std::size_t last,
                    const compare_options& options, coarse_result* out);

// Kernels of the k-nearest search's bounds (detail/spectral_bounds.hpp), here for this file's -O3 and
// target clones: sums of squared differences in eight independent double lanes, summed lane by
// lane at the end, so the result is the same for every input order of calls (and, on one
// machine, on every run).
double squared_difference(const float* a, const float* b, std::size_t n);
double squared_difference(const double* a, const double* b, std::size_t n);
double sum_of_squares(const float* a, std::size_t n);
// The same over the magnitudes of two half spectra of `n` bins, each magnitude taken in double
// from its float bin (a prepared structure keeps its spectra, not their magnitudes: a kilobyte
// a channel): the sum of (|a_f| - |b_f|)^2, and the sum of |a_f|^2.
double magnitude_squared_difference(const std::complex<float>* a, const std::complex<float>* b, std::size_t n);
double magnitude_sum_of_squares(const std::complex<float>* a, std::size_t n);
// |z| in double, as the two functions above take it.
inline double magnitude(std::complex<float> z) {
  const double re = z.real(), im = z.imag();
  return std::sqrt(re * re + im * im);
}
// The same for `count` candidates stored one after another (their prefixes, `prefix_n`
// doubles every `prefix_stride`, and their tails, `tail_n` floats each) against one query: each candidate's
// sum over the prefix, and over prefix and tail. One call per k-d tree leaf, in place of two
// or more calls per candidate.
void leaf_squared_differences(const double* query_prefix, const float* query_tail, const double* prefixes, const float* tails,
                              std::size_t count, std::size_t prefix_n, std::size_t prefix_stride, std::size_t tail_n, double* prefix_sums,
                              double* full_sums);
// The squared Euclidean distance from q to the box [lo, hi], coordinate by coordinate.
double squared_distance_to_box(const double* q, const double* lo, const double* hi, std::size_t n);

}  // namespace urbandict::similarity
