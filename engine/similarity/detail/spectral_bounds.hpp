#pragma once
// The lower bounds of compare().distance that the nearest-neighbour searches and
// candidate_index prune by: per structure a rotation- and mirror-invariant feature vector (the
// k-d tree's coordinates) and the rest of its spectrum.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "similarity/align.hpp"
#include "similarity/batch.hpp"
#include "similarity/neighbours.hpp"

namespace urbandict::similarity::detail {

// Why the bounds below hold, and what they give away for rounding.
//
// compare() works on the (single-precision FFT) spectra A, B of the N rays; for the RMS norm
// its squared geometric distance at a rotation is sum_f w_f |A_f - e^{i f a} B_f|^2 / N^2
// (w_f = 1 at bins 0 and N/2, else 2), summed over the channels with their weights, and since
// |x - y| >= ||x| - |y|| each bin is at least w_f (|A_f| - |B_f|)^2 / N^2 whatever the rotation
// or mirror: the Euclidean distance P of the feature vectors (over any set of bins) is a lower
// bound. The k-d tree holds the first `prefix_bins` bins; the rest of the half spectrum is kept
// beside it (as float) to refine a candidate's bound before its exact compare().
//
// Octave norms (RMS norm): the tree also holds, per channel, the Euclidean norm of the tail's
// features in each octave of bins above the prefix ([16, 32), [32, 64), ... up to N/2 with the
// default prefix). On a block of bins ||x - y|| >= | ||x|| - ||y|| |, so these coordinates too
// count towards a lower bound (the candidates' own bounds still sum the tail bin by bin). The
// cells' bounds, which had only the prefix, then take in the high frequencies, where the shapes
// of real parcels differ much (with a bound on the first 64 bins alone, a query of the 100 000
// generated structures made 2.7 times as many comparisons), and a query opens fewer leaves.
// Not for the max norm, whose interpolation loss (1 - cos(pi f / N), up to 1 at N/2) the
// tree's cells could not then bound.
//
// Rounding: compare() evaluates the squared distance as (E_a + E_b - 2 corr) / N, which loses
// some 1e-15 (at worst 1e-13) of the energies to cancellation, so a distance near zero may come
// out up to about 3e-7 of the RMS radius below the true one. Every bound is lowered by
// numeric_slack x (the sum of the two RMS radii), 1e-6; for the max norm, which works on the
// rays themselves and not on their float FFT, by 2e-5. (Over the 160 000 nearest pairs of the
// 20 000 rotated copies in the tests, compare() never came out below the unlowered bound.)
//
// Max norm: compare() takes the largest per-ray deviation at the RMS-optimal rotation, with
// one side's rays interpolated linearly. The largest deviation is at least the RMS one, and
// linear interpolation at a fraction t is a filter of gain g_f = |(1 - t) + t e^{i 2 pi f / N}|
// >= cos(pi f / N) on bin f, so |A_f| - g_f |B_f| >= (|A_f| - |B_f|) - (1 - cos(pi f / N)) |B_f|:
// the bound loses the larger of the two structures' features weighted by 1 - cos(pi f / N)
// (a fraction of a percent of the radius, since the energy is in the low bins).
//
// Relative units: the pair's scale 2 / (r_a + r_b) is exact once the candidate is known; to
// bound a whole k-d tree cell, r_b <= r_a + P / sqrt(parcel_weight) since bin 0 of the parcel
// channel is the mean radius (times sqrt(parcel_weight)), with 0.1 % for the FFT's rounding.
//
// Height: compare() adds height_weight x |h_a - h_b| (a missing height counts as 0); the
// features carry height_weight x h as one more coordinate, so a cell at Euclidean distance e
// holds candidates with P^2 + h^2 >= e^2, and the minimum over that arc of bound(P) + h is at
// one of its ends (the bound is zero, then concave in P), which is what bounds::cell takes.
constexpr double numeric_slack = 1e-6;
constexpr double max_norm_slack = 2e-5;
constexpr double radius_slack = 1.001;

// As align.cpp computes them, so that bounds and distances share the same numbers.
inline double height_term(const signature& a, const signature& b, const compare_options& o) {
  if (!a.height_m && !b.height_m) return 0.0;
  return o.height_weight * std::abs(a.height_m.value_or(0.0) - b.height_m.value_or(0.0));
}

inline double pair_scale(const signature& a, const signature& b, const compare_options& o) {
  if (o.units == error_units::metres) return 1.0;
  const double mean = 0.5 * (a.mean_radius + b.mean_radius);
  return mean > 0 ? 1.0 / mean : 1.0;
}

// Throws std::invalid_argument unless every structure is prepared alike (and they are fewer than 2^32).
void check_inputs(const std::vector<prepared>& all);

// The feature vectors and the bounds built on them.
class bounds {
public:
  bounds(const std::vector<prepared>& all, const knn_options& options);

  // The bounds address structures by slot: at first a slot is the structure's index; after
  // arrange(), its place in the k-d tree's leaf order.
  std::size_t dims() const { return m_dims; }
  std::size_t size() const { return m_all.size(); }
  const double* row(std::size_t slot) const { return m_values.data() + slot * m_dims; }
  std::size_t slot_of(std::size_t structure) const { return m_slot.empty() ? structure : m_slot[structure]; }

  // Moves every per-structure array into `order` (order[slot] = the structure there), the
  // tree's leaf order: a leaf's candidates are then read from consecutive memory, where in
  // input order each one was a cache miss per array (its features, tail, loss and radius).
  // One array at a time, so the copy held beside them is never more than the largest.
  void arrange(const std::vector<std::uint32_t>& order);
  bool refinable() const { return m_usable && m_tail > 0; }

  // A lower bound of compare(all[q], all[c]).distance from the k-d tree's coordinates.
  double pair(std::size_t q, std::size_t c) const { return from(q, c, prefix_sum(q, c), std::max(m_loss_prefix[q], m_loss_prefix[c])); }

  // The same bound with every bin of the spectrum, tighter and dearer: the rest of the
  // spectrum is read in chunks, from the low frequencies up, and once the bins read so far put
  // the bound above `limit` the answer is +infinity without reading the others (any subset of
  // the bins gives a bound, and the loss subtracted is that of all of them, never less).
  double refined(std::size_t q, std::size_t c, double limit) const {
    const float* a = m_tails.data() + q * m_tail;
    const float* b = m_tails.data() + c * m_tail;
    const double loss = std::max(m_loss_full[q], m_loss_full[c]);
    double sum = prefix_sum(q, c);
    constexpr std::size_t chunk = 64;
    double bound = 0;
    for (std::size_t d = 0; d < m_tail; d += chunk) {
      sum += squared_difference(a + d, b + d, std::min(chunk, m_tail - d));
      bound = from(q, c, sum, loss);
      if (bound > limit) return std::numeric_limits<double>::infinity();
    }
    return bound;
  }

  bool refined_above(std::size_t q, std::size_t c, double limit) const { return refined(q, c, limit) > limit; }

  // pair() and refined() (without its early exit) of q against the consecutive slots
  // [first, first + count), from one pass over their features (arrange() makes a leaf's
  // slots consecutive). `prefix` and `full` receive the bounds, `count` <= leaf_capacity.
  static constexpr std::size_t leaf_capacity = 64;
  void leaf(std::size_t q, std::size_t first, std::size_t count, double* prefix, double* full) const {
    double prefix_sum[leaf_capacity], full_sum[leaf_capacity];
    leaf_squared_differences(row(q), m_tails.data() + q * m_tail, row(first), m_tails.data() + first * m_tail, count, m_spectral, m_dims, m_tail,
                             prefix_sum, full_sum);
    for (std::size_t i = 0; i < count; ++i) {
      const std::size_t c = first + i;
      prefix[i] = from(q, c, prefix_sum[i], std::max(m_loss_prefix[q], m_loss_prefix[c]));
      full[i] = refinable() ? from(q, c, full_sum[i], std::max(m_loss_full[q], m_loss_full[c])) : prefix[i];
    }
  }

  // A lower bound of compare(all[q], all[c]).distance for every c whose tree coordinates are
  // at least sqrt(e2) from q's.
  double cell(std::size_t q, double e2) const {
    if (!m_usable) return 0.0;
    const double e = std::sqrt(e2);
    // The candidate's loss is at most q's plus eta x P; its RMS radius at most the largest.
    const double a = 1 - m_slack - m_eta;
    const double b = m_loss_prefix[q] + m_slack * (m_rms[q] + m_max_rms);
    if (!(a > 0)) return 0.0;
    const double geometric = std::max(0.0, a * e - b) * cell_scale(q, e);
    if (!m_height) return geometric;
    // The arc's other end: all of the distance in height, none in shape.
    const double p0 = b / a;
    const double in_height = std::sqrt(std::max(0.0, e2 - p0 * p0));
    // Heights enter the features as height_weight x h, the term as height_weight x |dh|.
    return std::max(0.0, std::min(geometric, in_height) - 1e-12 * (1 + m_max_height_feature));
  }

private:
  // (The sums are batch.cpp's vectorised kernels.)
  double prefix_sum(std::size_t q, std::size_t c) const { return squared_difference(row(q), row(c), m_spectral); }

  double from(std::size_t q, std::size_t c, double sum, double loss) const {
    if (!m_usable) return 0.0;
    const double geometric = (1 - m_slack) * std::sqrt(sum) - loss - m_slack * (m_rms[q] + m_rms[c]);
    // Metres and no height term: nothing more to read (the signatures are elsewhere in
    // memory, one cache miss per candidate).
    if (m_plain) return std::max(0.0, geometric);
    const signature& sa = *m_all[structure(q)].sig;
    const signature& sb = *m_all[structure(c)].sig;
    return std::max(0.0, geometric) * pair_scale(sa, sb, m_o) + height_term(sa, sb, m_o);
  }

  std::size_t structure(std::size_t slot) const { return m_structure.empty() ? slot : m_structure[slot]; }

  double cell_scale(std::size_t q, double p) const {
    if (m_o.units == error_units::metres) return 1.0;
    const double r = m_all[structure(q)].sig->mean_radius;
    if (!(r > 0) || !(m_sqrt_wp > 0)) return 0.0;
    return 2.0 / (radius_slack * (2 * r + p / m_sqrt_wp));
  }

  // The constructor's parts: the layout of the features (what their dimensions hold), then
  // one structure's row, tail and losses.
  struct layout {
    int samples = 0;
    std::size_t half = 0, bins = 0;
    bool max_norm = false;
    double wp = 0, wb = 0;
    std::vector<std::size_t> octaves;
  };
  layout lay_out(const knn_options& options);
  void fill(std::size_t i, const layout& l);

  const std::vector<prepared>& m_all;
  compare_options m_o;
  bool m_usable = true;
  bool m_height = false;
  bool m_plain = false;  // metres, and the height term 0 for every pair
  std::size_t m_channels = 2, m_spectral = 0, m_dims = 0, m_tail = 0;
  std::size_t m_norms = 0;      // octave norms, after the m_spectral prefix coordinates
  std::size_t m_height_at = 0;  // the height coordinate's place, after them
  double m_slack = numeric_slack, m_eta = 0, m_sqrt_wp = 0;
  double m_max_rms = 0, m_max_height_feature = 0;
  std::vector<double> m_values;              // n x dims: the tree's coordinates (prefix, octave norms, height)
  std::vector<float> m_tails;                // n x m_tail: the other bins
  std::vector<double> m_loss_prefix, m_loss_full;  // max norm: the interpolation's loss on the prefix, on all bins
  std::vector<double> m_rms;                 // sqrt((w_p E_p + w_b E_b) / N)
  std::vector<std::uint32_t> m_structure, m_slot;  // after arrange(): slot to structure, structure to slot
};

}  // namespace urbandict::similarity::detail
