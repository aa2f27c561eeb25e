#include "similarity/neighbours.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <complex>
#include <cstdint>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <numeric>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>

#include "core/parallel.hpp"
#include "similarity/batch.hpp"

namespace urbandict::similarity {
namespace {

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

// compare() is reentrant (align.cpp keeps its KISS FFT plans per thread), so queries run on
// several threads; the switch stays so a change there can be undone here in one place.
constexpr bool compare_is_thread_safe = true;
constexpr std::size_t leaf_size = 8;
constexpr std::size_t check_every = 128;  // compare() calls between two progress checks

bool closer(const neighbour& a, const neighbour& b) {
  return a.distance < b.distance || (a.distance == b.distance && a.index < b.index);
}

// Keeps the best k of the offered neighbours, sorted by (distance, index).
void offer(std::vector<neighbour>& best, std::size_t k, const neighbour& n) {
  if (best.size() == k && !closer(n, best.back())) return;
  best.insert(std::upper_bound(best.begin(), best.end(), n, closer), n);
  if (best.size() > k) best.pop_back();
}

double kth_distance(const std::vector<neighbour>& best, std::size_t k) {
  return best.size() == k ? best.back().distance : std::numeric_limits<double>::infinity();
}

neighbour as_neighbour(std::size_t index, const comparison& c) {
  return {.index = static_cast<std::uint32_t>(index), .mirrored = c.mirrored, .distance = c.distance, .rotation_deg = c.rotation_deg};
}

// As align.cpp computes them, so that bounds and distances share the same numbers.
double height_term(const signature& a, const signature& b, const compare_options& o) {
  if (!a.height_m && !b.height_m) return 0.0;
  return o.height_weight * std::abs(a.height_m.value_or(0.0) - b.height_m.value_or(0.0));
}

double pair_scale(const signature& a, const signature& b, const compare_options& o) {
  if (o.units == error_units::metres) return 1.0;
  const double mean = 0.5 * (a.mean_radius + b.mean_radius);
  return mean > 0 ? 1.0 / mean : 1.0;
}

void check_inputs(const std::vector<prepared>& all) {
  // Structures are numbered in 32 bits (the tree, the heap and the lists).
  if (all.size() > std::numeric_limits<std::uint32_t>::max()) throw std::invalid_argument("more than 2^32 - 1 structures");
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (all[i].sig == nullptr) throw std::invalid_argument("structure " + std::to_string(i) + " has no signature");
    if (all[i].sig->samples != all.front().sig->samples || all[i].sig->angles != all.front().sig->angles)
      throw std::invalid_argument("signatures of different K or oversampling cannot be compared");
    if (all[i].parcel_spectrum.size() != all.front().parcel_spectrum.size() ||
        (!all[i].building_spectrum.empty() && all[i].building_spectrum.size() != all[i].parcel_spectrum.size()))
      throw std::invalid_argument("structure " + std::to_string(i) + " is not prepared");
  }
}

// The feature vectors and the bounds built on them.
class bounds {
public:
  bounds(const std::vector<prepared>& all, const knn_options& options) : m_all(all), m_o(options.compare) {
    const compare_options& o = m_o;
    m_usable = o.parcel_weight >= 0 && o.building_weight >= 0 && o.height_weight >= 0 && std::isfinite(o.parcel_weight) &&
               std::isfinite(o.building_weight) && std::isfinite(o.height_weight);
    if (all.empty()) return;
    const int n = all.front().sig->samples;
    const std::size_t half = all.front().parcel_spectrum.size();
    const std::size_t bins = std::clamp<std::size_t>(static_cast<std::size_t>(std::max(options.prefix_bins, 1)), 1, half);
    const bool max_norm = o.norm == error_norm::max;
    m_slack = max_norm ? max_norm_slack : numeric_slack;
    // The building channel's features only when some structure has a building (and it
    // counts): otherwise they are all 0, and the sums would only add zeros.
    const double wb_used = std::max(0.0, o.building_weight);
    bool buildings = false;
    for (const auto& p : all) buildings = buildings || (wb_used > 0 && p.building_energy > 0);
    m_channels = buildings ? 2 : 1;
    m_spectral = m_channels * bins;
    m_tail = m_channels * (half - bins);
    for (const auto& p : all) m_height = m_height || (o.height_weight > 0 && p.sig->height_m.has_value());
    // height_term() is exactly 0 when no structure has a height, or when the weight is 0 and
    // every height finite.
    bool heights_finite = true, any_height = false;
    for (const auto& p : all) {
      any_height = any_height || p.sig->height_m.has_value();
      heights_finite = heights_finite && std::isfinite(p.sig->height_m.value_or(0.0));
    }
    m_plain = o.units == error_units::metres && (!any_height || (o.height_weight == 0 && heights_finite));
    // The octaves of the tail, [bins, 2 bins), [2 bins, 4 bins), ..., the last one up to half.
    std::vector<std::size_t> octaves{bins};
    while (octaves.back() < half) octaves.push_back(std::min(half, 2 * octaves.back()));
    m_norms = max_norm ? 0 : m_channels * (octaves.size() - 1);
    m_height_at = m_spectral + m_norms;
    m_dims = m_height_at + (m_height ? 1 : 0);
    const auto interpolation_loss = [&](std::size_t f) { return max_norm ? 1.0 - std::cos(M_PI * static_cast<double>(f) / n) : 0.0; };
    m_eta = interpolation_loss(bins - 1);
    m_sqrt_wp = std::sqrt(std::max(0.0, o.parcel_weight));
    const double wp = std::max(0.0, o.parcel_weight), wb = std::max(0.0, o.building_weight);
    m_values.resize(all.size() * m_dims);
    m_tails.resize(all.size() * m_tail);
    m_loss_prefix.resize(all.size());
    m_loss_full.resize(all.size());
    m_rms.resize(all.size());
    for (std::size_t i = 0; i < all.size(); ++i) {
      // data() + offset, not &v[offset]: with every bin in the prefix the tails are empty, and
      // indexing an empty vector is undefined (UBSan in the ASan build said so).
      double* row = m_values.data() + i * m_dims;
      float* tail = m_tails.data() + i * m_tail;
      double loss = 0;
      for (std::size_t f = 0; f < half; ++f) {
        const bool edge = f == 0 || (n % 2 == 0 && f == static_cast<std::size_t>(n / 2));
        const double w = edge ? 1.0 : 2.0;
        const double parcel = std::sqrt(w * wp) * std::abs(std::complex<double>(all[i].parcel_spectrum[f])) / n;
        const double building = std::sqrt(w * wb) * std::abs(std::complex<double>(all[i].building_bin(f))) / n;
        if (f < bins) {
          row[m_channels * f] = parcel;
          if (m_channels == 2) row[2 * f + 1] = building;
        } else {
          tail[m_channels * (f - bins)] = static_cast<float>(parcel);
          if (m_channels == 2) tail[2 * (f - bins) + 1] = static_cast<float>(building);
        }
        const double eta = interpolation_loss(f);
        loss += eta * eta * (parcel * parcel + building * building);
        if (f + 1 == bins) m_loss_prefix[i] = std::sqrt(loss);
      }
      // From the tail as stored (float), the features the refined bounds read too.
      if (m_norms > 0)
        for (std::size_t octave = 0; octave + 1 < octaves.size(); ++octave)
          for (std::size_t channel = 0; channel < m_channels; ++channel) {
            double e = 0;
            for (std::size_t f = octaves[octave]; f < octaves[octave + 1]; ++f) {
              const double t = tail[m_channels * (f - bins) + channel];
              e += t * t;
            }
            row[m_spectral + m_channels * octave + channel] = std::sqrt(e);
          }
      m_loss_full[i] = std::sqrt(loss);
      if (m_height) {
        row[m_height_at] = o.height_weight * all[i].sig->height_m.value_or(0.0);
        m_max_height_feature = std::max(m_max_height_feature, std::abs(row[m_height_at]));
      }
      m_rms[i] = std::sqrt(std::max(0.0, (wp * all[i].parcel_energy + wb * all[i].building_energy) / n));
      m_max_rms = std::max(m_max_rms, m_rms[i]);
    }
  }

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
  void arrange(const std::vector<std::uint32_t>& order) {
    auto permuted = [&](auto& v, std::size_t width) {
      std::remove_reference_t<decltype(v)> out(v.size());
      for (std::size_t slot = 0; slot < order.size(); ++slot)
        std::copy_n(v.begin() + static_cast<std::ptrdiff_t>(order[slot] * width), width, out.begin() + static_cast<std::ptrdiff_t>(slot * width));
      v.swap(out);
    };
    permuted(m_values, m_dims);
    permuted(m_tails, m_tail);
    permuted(m_loss_prefix, 1);
    permuted(m_loss_full, 1);
    permuted(m_rms, 1);
    m_structure.assign(order.begin(), order.end());
    m_slot.assign(order.size(), 0);
    for (std::size_t slot = 0; slot < order.size(); ++slot) m_slot[order[slot]] = static_cast<std::uint32_t>(slot);
  }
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

// A k-d tree of the feature vectors: cells split at the median of their widest coordinate.
class kd_tree {
public:
  explicit kd_tree(const bounds& f) : m_f(f), m_dims(f.dims()) {
    m_order.resize(f.size());
    std::iota(m_order.begin(), m_order.end(), std::uint32_t{0});
    if (!m_order.empty()) build(0, m_order.size());
  }
  // A tree of some of the structures only (`points`, before bounds::arrange()).
  kd_tree(const bounds& f, std::vector<std::uint32_t> points) : m_f(f), m_dims(f.dims()), m_order(std::move(points)) {
    if (!m_order.empty()) build(0, m_order.size());
  }

  struct node {
    std::uint32_t begin = 0, end = 0;
    std::int32_t left = -1, right = -1;
  };

  const std::vector<node>& nodes() const { return m_nodes; }
  std::uint32_t point(std::size_t i) const { return m_order[i]; }
  const std::vector<std::uint32_t>& order() const { return m_order; }

  // Squared Euclidean distance from a feature vector to a cell's box.
  double box_distance2(std::size_t n, const double* q) const {
    return squared_distance_to_box(q, &m_lo[n * m_dims], &m_hi[n * m_dims], m_dims);
  }

private:
  std::int32_t build(std::size_t begin, std::size_t end) {
    const auto id = static_cast<std::int32_t>(m_nodes.size());
    m_nodes.push_back({static_cast<std::uint32_t>(begin), static_cast<std::uint32_t>(end), -1, -1});
    m_lo.resize(m_nodes.size() * m_dims, std::numeric_limits<double>::infinity());
    m_hi.resize(m_nodes.size() * m_dims, -std::numeric_limits<double>::infinity());
    double* lo = &m_lo[static_cast<std::size_t>(id) * m_dims];
    double* hi = &m_hi[static_cast<std::size_t>(id) * m_dims];
    for (std::size_t i = begin; i < end; ++i) {
      const double* r = m_f.row(m_order[i]);
      for (std::size_t d = 0; d < m_dims; ++d) {
        lo[d] = std::min(lo[d], r[d]);
        hi[d] = std::max(hi[d], r[d]);
      }
    }
    if (end - begin <= leaf_size) return id;
    std::size_t widest = 0;
    for (std::size_t d = 1; d < m_dims; ++d)
      if (hi[d] - lo[d] > hi[widest] - lo[widest]) widest = d;
    if (!(hi[widest] > lo[widest])) return id;  // all equal: a leaf, however many
    const std::size_t middle = begin + (end - begin) / 2;
    std::nth_element(m_order.begin() + static_cast<std::ptrdiff_t>(begin), m_order.begin() + static_cast<std::ptrdiff_t>(middle),
                     m_order.begin() + static_cast<std::ptrdiff_t>(end), [&](std::uint32_t x, std::uint32_t y) {
                       const double vx = m_f.row(x)[widest], vy = m_f.row(y)[widest];
                       return vx < vy || (vx == vy && x < y);
                     });
    const std::int32_t left = build(begin, middle);
    const std::int32_t right = build(middle, end);
    m_nodes[static_cast<std::size_t>(id)].left = left;
    m_nodes[static_cast<std::size_t>(id)].right = right;
    return id;
  }

  const bounds& m_f;
  std::size_t m_dims;
  std::vector<std::uint32_t> m_order;
  std::vector<node> m_nodes;
  std::vector<double> m_lo, m_hi;
};

struct entry {
  double key;
  std::uint32_t id;
  bool is_point;
};

// Min-heap order on the key; ties in a fixed order so the search is the same on every run.
// A function object, not a function, so that std::push_heap and pop_heap can inline it
// instead of calling through a pointer.
struct later {
  bool operator()(const entry& a, const entry& b) const {
    if (a.key != b.key) return a.key > b.key;
    if (a.is_point != b.is_point) return !a.is_point;
    return a.id > b.id;
  }
};

// A neighbour as the search keeps it: with the rotation of the pair in structure-id order (as
// compare() aligns it before turning it to the caller's order), which a later query of the
// other structure turns to its own order exactly as compare() would.
struct found {
  neighbour n;
  double canonical_rotation = 0;
  bool reusable = false;  // false when the two structures have the same id (no canonical order)
};

bool closer_found(const found& a, const found& b) { return closer(a.n, b.n); }

void offer(std::vector<found>& best, std::size_t k, const found& f) {
  if (best.size() == k && !closer(f.n, best.back().n)) return;
  best.insert(std::upper_bound(best.begin(), best.end(), f, closer_found), f);
  if (best.size() > k) best.pop_back();
}

double kth_distance(const std::vector<found>& best, std::size_t k) {
  return best.size() == k ? best.back().n.distance : std::numeric_limits<double>::infinity();
}

// A comparison a query made that did not end among its k nearest, kept for the other structure's
// query: the pair's distance and canonical rotation, as found keeps them.
struct compared_pair {
  double distance = 0;
  double canonical_rotation = 0;
  std::uint32_t index = 0;
  bool mirrored = false;
};

// Comparisons beyond the k nearest that a finished query keeps: the nearest of them, which are
// the ones the other structure's query is likely to need (its k-th distance is about the same).
// Without them a fifth of the comparisons were made a second time, of pairs whose first query
// had compared and dropped them; the nearest 16 hold about four fifths of what all of them
// would save (on 100 000 tiled Tenerife parcels 37.5 -> 32.5 comparisons a query, all 31.3;
// Bubenec plots 42.9 -> 37.2, all 35.0) for at most 384 bytes a structure while the search runs.
constexpr std::size_t farther_kept = 16;

// What finished queries leave for the others. d(a, b) = d(b, a) exactly (compare() aligns every
// pair in structure-id order), so when q meets a candidate c whose own query has finished:
// if q is among c's k nearest, the pair's comparison is there; if not, and c has k, then
// d(q, c) >= c's k-th distance, a lower bound as good as any other; and if that bound is not
// enough, the comparison may still be among those c made and kept (farther_kept). The results
// are the same whichever queries have finished (a query being answered on another thread
// simply does not count yet), so they do not depend on the threads; only the number of
// compare() calls does.
struct finished_queries {
  const std::vector<std::vector<neighbour>>* results = nullptr;
  std::vector<std::vector<double>> canonical;  // per query, its neighbours' canonical rotations (NaN: not reusable)
  std::vector<std::vector<compared_pair>> farther;  // per query, comparisons kept beyond the k nearest
  std::unique_ptr<std::atomic<bool>[]> done;   // set (release) once results[q], canonical[q] and farther[q] are written

  explicit finished_queries(const std::vector<std::vector<neighbour>>& out)
      : results(&out), canonical(out.size()), farther(out.size()), done(new std::atomic<bool>[out.size()]) {
    for (std::size_t i = 0; i < out.size(); ++i) done[i].store(false, std::memory_order_relaxed);
  }
};

// compare(all[q], all[j]) from the canonical rotation of the pair: what compare() does when
// the second structure has the lower id.
neighbour oriented(std::size_t j, double distance, double canonical_rotation, bool mirrored, bool q_is_lower) {
  double rotation = canonical_rotation;
  if (!q_is_lower && !mirrored && rotation != 0) rotation = 360.0 - rotation;
  return {.index = static_cast<std::uint32_t>(j), .mirrored = mirrored, .distance = distance, .rotation_deg = rotation};
}

struct counters {
  std::size_t compares = 0;
  std::size_t queries = 0;
  std::vector<entry> heap;         // the search's workspace, one per thread
  std::vector<found> best;         // likewise
  std::vector<found> compared;     // likewise: the comparisons the query made
  std::mutex* serial = nullptr;    // held around compare() when it is not thread-safe
};

// compare(), counted, with a progress check now and then.
comparison exact(const prepared& a, const prepared& b, const compare_options& o, counters& c, const progress& p) {
  if (++c.compares % check_every == 0) p.check();
  if (c.serial == nullptr) return compare(a, b, o);
  std::lock_guard<std::mutex> lock(*c.serial);
  return compare(a, b, o);
}

// compare(all[q], all[j]), with the pair's canonical rotation: the comparison is made in
// structure-id order and turned to q's order as compare() itself does, bit for bit.
found exact_found(std::size_t q, std::size_t j, const std::vector<prepared>& all, const compare_options& o, counters& c,
                  const progress& p) {
  const std::int64_t iq = all[q].sig->structure_id, ij = all[j].sig->structure_id;
  if (iq == ij) return {as_neighbour(j, exact(all[q], all[j], o, c, p)), 0.0, false};
  const bool q_is_lower = iq < ij;
  const comparison r = q_is_lower ? exact(all[q], all[j], o, c, p) : exact(all[j], all[q], o, c, p);
  return {oriented(j, r.distance, r.rotation_deg, r.mirrored, q_is_lower), r.rotation_deg, true};
}

// Best-first search of the k-d tree: cells and candidates in increasing lower bound, exact
// distances while the next bound is not above the current k-th best.
class exact_search {
public:
  exact_search(const std::vector<prepared>& all, const knn_options& options)
      : m_all(all), m_o(options), m_bounds(all, options), m_tree(m_bounds) {
    m_bounds.arrange(m_tree.order());
  }

  // The i-th structure in the tree's leaf order. Queries taken in this order come in runs of
  // alike structures (the same leaf, then its neighbouring cells), which visit mostly the same
  // candidates: their features and spectra are still in the cache from the previous query,
  // where in input order every query reads its candidates afresh from memory. The results do
  // not depend on the order.
  std::size_t in_tree_order(std::size_t i) const { return m_tree.point(i); }

  // The k nearest of q into `out` (and, with `shared`, their canonical rotations into
  // shared->canonical[q], q then marked done).
  void query(std::size_t q, std::size_t k, std::vector<neighbour>& out, counters& c, const progress& p,
             finished_queries* shared = nullptr) const {
    std::vector<entry>& heap = c.heap;
    std::vector<found>& best = c.best;
    best.clear();
    heap.clear();
    c.compared.clear();
    if (k > 0 && !m_tree.nodes().empty()) search(q, k, best, c, p, shared);
    out.resize(best.size());
    for (std::size_t i = 0; i < best.size(); ++i) out[i] = best[i].n;
    out.shrink_to_fit();
    if (shared != nullptr) {
      auto& rotations = shared->canonical[q];
      rotations.resize(best.size());
      for (std::size_t i = 0; i < best.size(); ++i) rotations[i] = best[i].reusable ? best[i].canonical_rotation : NAN;
      keep_farther(k, best, c.compared, shared->farther[q]);
      shared->done[q].store(true, std::memory_order_release);
    }
    ++c.queries;
  }

private:
  // The nearest farther_kept of the comparisons that did not end among the k nearest (with
  // fewer than k found, every comparison did), in (distance, index) order, the pairs of equal
  // ids left out (they have no canonical order).
  static void keep_farther(std::size_t k, const std::vector<found>& best, std::vector<found>& compared, std::vector<compared_pair>& out) {
    if (best.size() < k) return;
    const auto beyond = std::partition(compared.begin(), compared.end(), [&](const found& f) { return f.reusable && closer(best.back().n, f.n); });
    const auto kept = compared.begin() + static_cast<std::ptrdiff_t>(std::min<std::size_t>(farther_kept, static_cast<std::size_t>(beyond - compared.begin())));
    std::partial_sort(compared.begin(), kept, beyond, closer_found);
    out.reserve(static_cast<std::size_t>(kept - compared.begin()));
    for (auto f = compared.begin(); f != kept; ++f)
      out.push_back({f->n.distance, f->canonical_rotation, static_cast<std::uint32_t>(f->n.index), f->n.mirrored});
  }

  // What a finished query of j says about the pair (q, j): its comparison, or that it is
  // farther than `kth` (true), or nothing (false).
  bool from_finished(std::size_t q, std::uint32_t j, std::size_t k, double kth, std::vector<found>& best,
                     const finished_queries& shared) const {
    if (!shared.done[j].load(std::memory_order_acquire)) return false;
    const std::vector<neighbour>& theirs = (*shared.results)[j];
    auto reuse = [&](double distance, double canonical, bool mirrored) {
      const bool q_is_lower = m_all[q].sig->structure_id < m_all[j].sig->structure_id;
      offer(best, k, found{oriented(j, distance, canonical, mirrored, q_is_lower), canonical, true});
      return true;
    };
    for (std::size_t i = 0; i < theirs.size(); ++i) {
      if (theirs[i].index != q) continue;
      const double canonical = shared.canonical[j][i];
      if (std::isnan(canonical)) return false;  // same ids: no canonical order, compare afresh
      return reuse(theirs[i].distance, canonical, theirs[i].mirrored);
    }
    // Not among j's k nearest: d(q, j) >= j's k-th distance (ties go by index, so equal is possible).
    if (theirs.size() == k && theirs.back().distance > kth) return true;
    for (const compared_pair& f : shared.farther[j])
      if (f.index == q) return reuse(f.distance, f.canonical_rotation, f.mirrored);
    return false;
  }

  void search(std::size_t q, std::size_t k, std::vector<found>& best, counters& c, const progress& p,
              const finished_queries* shared) const {
    std::vector<entry>& heap = c.heap;
    const std::size_t qs = m_bounds.slot_of(q);
    const double* fq = m_bounds.row(qs);
    heap.push_back({m_bounds.cell(qs, m_tree.box_distance2(0, fq)), 0, false});
    while (!heap.empty()) {
      std::pop_heap(heap.begin(), heap.end(), later{});
      const entry top = heap.back();
      heap.pop_back();
      const double kth = kth_distance(best, k);
      if (top.key > kth) break;
      if (top.is_point) {
        if (shared != nullptr && from_finished(q, top.id, k, kth, best, *shared)) continue;
        const found f = exact_found(q, top.id, m_all, m_o.compare, c, p);
        if (shared != nullptr) c.compared.push_back(f);
        offer(best, k, f);
        continue;
      }
      const kd_tree::node& n = m_tree.nodes()[top.id];
      if (n.left < 0) {
        // The candidate goes into the queue under its bound with every bin: candidates are
        // then compared in the order of the tighter bound, so the k-th distance falls sooner
        // and fewer candidates are compared before the search ends.
        for (std::uint32_t first = n.begin; first < n.end; first += bounds::leaf_capacity) {
          const std::size_t count = std::min<std::size_t>(bounds::leaf_capacity, n.end - first);
          double prefix[bounds::leaf_capacity], full[bounds::leaf_capacity];
          m_bounds.leaf(qs, first, count, prefix, full);
          for (std::size_t i = 0; i < count; ++i) {
            const std::uint32_t j = m_tree.point(first + i);
            if (j == q || prefix[i] > kth || full[i] > kth) continue;
            heap.push_back({full[i], j, true});
            std::push_heap(heap.begin(), heap.end(), later{});
          }
        }
        continue;
      }
      for (const std::int32_t child : {n.left, n.right}) {
        const double b = m_bounds.cell(qs, m_tree.box_distance2(static_cast<std::size_t>(child), fq));
        if (b > kth) continue;
        heap.push_back({b, static_cast<std::uint32_t>(child), false});
        std::push_heap(heap.begin(), heap.end(), later{});
      }
    }
  }

public:

private:
  const std::vector<prepared>& m_all;
  const knn_options& m_o;
  bounds m_bounds;
  kd_tree m_tree;
};

// Structures in order of mean radius (ties by index), and where each stands in it.
struct radius_order {
  std::vector<std::size_t> order, position;
  explicit radius_order(const std::vector<prepared>& all) : order(all.size()), position(all.size()) {
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      const double ra = all[a].sig->mean_radius, rb = all[b].sig->mean_radius;
      return ra < rb || (ra == rb && a < b);
    });
    for (std::size_t i = 0; i < order.size(); ++i) position[order[i]] = i;
  }
};

void window_query(std::size_t q, std::size_t k, const std::vector<prepared>& all, const knn_options& options,
                  const radius_order& r, std::vector<neighbour>& best, counters& c, const progress& p) {
  best.clear();
  const std::size_t n = all.size();
  if (k == 0 || n < 2) return;
  // 2 x window candidates (at least k), centred on the query where the ends allow.
  const std::size_t m = std::min(n - 1, std::max(2 * static_cast<std::size_t>(std::max(options.window, 0)), k));
  const std::size_t at = r.position[q];
  const std::size_t lo = std::min(at - std::min(at, m / 2), n - 1 - m);
  for (std::size_t i = lo; i <= lo + m; ++i) {
    const std::size_t j = r.order[i];
    if (j == q) continue;
    offer(best, k, as_neighbour(j, exact(all[q], all[j], options.compare, c, p)));
  }
  ++c.queries;
}

// Runs fn(query, counters&) for every query on `threads` threads (this one included), in
// chunks taken in turn; reports progress from this thread. Each query's result depends on
// nothing but its own inputs, so the threads change nothing but the time.
template <class Fn>
counters for_each_query(std::size_t queries, int threads, const progress& p, Fn&& fn) {
  std::size_t count = worker_count(threads, compare_is_thread_safe ? std::thread::hardware_concurrency() : 1u);
  const std::size_t chunk = std::clamp<std::size_t>(queries / (64 * std::max<std::size_t>(count, 1)), 1, 64);
  count = std::max<std::size_t>(1, std::min(count, (queries + chunk - 1) / chunk));
  std::atomic<std::size_t> next{0}, done{0};
  std::atomic<bool> stop{false};
  std::mutex guard, serial;
  std::exception_ptr failure;
  counters total;
  const int cap = t_thread_cap;
  auto work = [&](bool reporting) {
    const scoped_thread_cap same_cap(cap);
    counters mine;
    if (!compare_is_thread_safe && count > 1) mine.serial = &serial;
    try {
      while (!stop.load(std::memory_order_relaxed)) {
        const std::size_t begin = next.fetch_add(chunk);
        if (begin >= queries) break;
        const std::size_t end = std::min(queries, begin + chunk);
        for (std::size_t q = begin; q < end; ++q) {
          p.check();
          fn(q, mine);
        }
        const std::size_t finished = done.fetch_add(end - begin) + (end - begin);
        if (reporting) p.report(static_cast<double>(finished) / static_cast<double>(queries), "neighbours");
      }
    } catch (...) {
      stop = true;
      std::lock_guard<std::mutex> lock(guard);
      if (!failure) failure = std::current_exception();
    }
    std::lock_guard<std::mutex> lock(guard);
    total.compares += mine.compares;
    total.queries += mine.queries;
  };
  std::vector<std::thread> workers;
  try {
    for (std::size_t t = 1; t < count; ++t) workers.emplace_back(work, false);
  } catch (...) {
    // Could not start a thread: run on those that did start.
  }
  work(true);
  for (auto& w : workers) w.join();
  if (failure) std::rethrow_exception(failure);
  return total;
}

void publish(knn_statistics* statistics, const counters& c) {
  if (statistics != nullptr) *statistics = {c.compares, c.queries};
}

}  // namespace

// The tree holds the candidates; every structure's features are arranged with the candidates
// first, in the tree's leaf order, so a leaf's candidates are consecutive slots for
// bounds::leaf(), and any structure can be a query.
struct candidate_index::impl {
  bounds features;
  kd_tree tree;
  std::size_t candidates;
  impl(const std::vector<prepared>& all, const std::vector<std::uint32_t>& among, const knn_options& o)
      : features(all, o), tree(features, among), candidates(among.size()) {
    std::vector<std::uint32_t> order = tree.order();
    std::vector<bool> in(all.size(), false);
    for (const std::uint32_t c : order) in[c] = true;
    for (std::uint32_t s = 0; s < all.size(); ++s)
      if (!in[s]) order.push_back(s);
    features.arrange(order);
  }
};

candidate_index::candidate_index(const std::vector<prepared>& all, const std::vector<std::uint32_t>& among, const compare_options& o) {
  check_inputs(all);
  std::vector<std::uint32_t> sorted = among;
  std::sort(sorted.begin(), sorted.end());
  if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end() || (!sorted.empty() && sorted.back() >= all.size()))
    throw std::invalid_argument("candidate_index: the candidates must be distinct structures");
  knn_options options;
  options.compare = o;
  m = std::make_unique<impl>(all, among, options);
}

candidate_index::~candidate_index() = default;

void candidate_index::within(std::size_t query, double radius, std::vector<std::uint32_t>& out) const {
  nearest_within(query, radius, std::numeric_limits<std::size_t>::max(), out);
}

void candidate_index::nearest_within(std::size_t query, double radius, std::size_t limit, std::vector<std::uint32_t>& out) const {
  out.clear();
  const kd_tree& tree = m->tree;
  if (tree.nodes().empty() || limit == 0) return;
  const bounds& f = m->features;
  const std::size_t qs = f.slot_of(query);
  const double* fq = f.row(qs);
  // Best first: cells in increasing bound; `kept` holds the `limit` of least (bound, index) so
  // far, the largest on top. A cell whose bound is above the radius, or above the largest kept
  // once `limit` are kept, holds none of the answer (a candidate's bound is never below its
  // cell's; at equal bounds a lower index could still enter, so equal cells are opened), so the
  // answer is the `limit` of least bound within the radius, ties to the lower index, whatever
  // the order of the visits.
  using cell_entry = std::pair<double, std::int32_t>;
  using kept_entry = std::pair<double, std::uint32_t>;
  thread_local std::vector<cell_entry> cells;
  thread_local std::vector<kept_entry> kept;
  cells.clear();
  kept.clear();
  const auto nearer_first = [](const cell_entry& a, const cell_entry& b) { return a > b; };
  const auto beyond = [&](double bound) { return bound > radius || (kept.size() == limit && bound > kept.front().first); };
  const auto open = [&](std::int32_t id) {
    const double bound = f.cell(qs, tree.box_distance2(static_cast<std::size_t>(id), fq));
    if (beyond(bound)) return;
    cells.emplace_back(bound, id);
    std::push_heap(cells.begin(), cells.end(), nearer_first);
  };
  open(0);
  while (!cells.empty()) {
    std::pop_heap(cells.begin(), cells.end(), nearer_first);
    const cell_entry top = cells.back();
    cells.pop_back();
    if (beyond(top.first)) break;  // every cell left is at least as far
    const kd_tree::node& n = tree.nodes()[static_cast<std::size_t>(top.second)];
    if (n.left >= 0) {
      open(n.left);
      open(n.right);
      continue;
    }
    for (std::uint32_t first = n.begin; first < n.end; first += bounds::leaf_capacity) {
      const std::size_t count = std::min<std::size_t>(bounds::leaf_capacity, n.end - first);
      double prefix[bounds::leaf_capacity], full[bounds::leaf_capacity];
      f.leaf(qs, first, count, prefix, full);
      for (std::size_t i = 0; i < count; ++i) {
        const std::uint32_t j = tree.point(first + i);
        // (A bound that is not a number bounds nothing: taken as 0, as within() keeps it.)
        const double bound = std::isnan(full[i]) ? 0.0 : full[i];
        if (j == query || prefix[i] > radius || bound > radius) continue;
        const kept_entry candidate{bound, j};
        if (kept.size() < limit) {
          kept.push_back(candidate);
          std::push_heap(kept.begin(), kept.end());
        } else if (candidate < kept.front()) {
          std::pop_heap(kept.begin(), kept.end());
          kept.back() = candidate;
          std::push_heap(kept.begin(), kept.end());
        }
      }
    }
  }
  out.reserve(kept.size());
  for (const auto& [bound, j] : kept) out.push_back(j);
  std::sort(out.begin(), out.end());
}

std::vector<std::vector<neighbour>> nearest_neighbours(const std::vector<prepared>& all, const knn_options& options,
                                                       const progress& p, knn_statistics* statistics) {
  check_inputs(all);
  std::vector<std::vector<neighbour>> out(all.size());
  const std::size_t k = all.empty() ? 0 : std::min(static_cast<std::size_t>(std::max(options.k, 0)), all.size() - 1);
  p.report(0.0, "neighbours");
  counters c;
  if (options.how == knn_options::method::size_window) {
    const radius_order r(all);
    c = for_each_query(all.size(), options.threads, p, [&](std::size_t q, counters& mine) {
      window_query(q, k, all, options, r, out[q], mine, p);
    });
  } else {
    const exact_search search(all, options);
    finished_queries shared(out);
    c = for_each_query(all.size(), options.threads, p, [&](std::size_t i, counters& mine) {
      const std::size_t q = search.in_tree_order(i);
      search.query(q, k, out[q], mine, p, &shared);
    });
  }
  p.report(1.0, "neighbours");
  publish(statistics, c);
  return out;
}

std::vector<neighbour> nearest_of(std::size_t query, const std::vector<prepared>& all, const knn_options& options,
                                  knn_statistics* statistics) {
  if (query >= all.size()) throw std::out_of_range("no structure number " + std::to_string(query));
  check_inputs(all);
  const std::size_t k = std::min(static_cast<std::size_t>(std::max(options.k, 0)), all.size() - 1);
  std::vector<neighbour> best;
  counters c;
  const progress none;
  if (k == 0) {
    publish(statistics, c);
    return best;
  }
  if (options.how == knn_options::method::size_window) {
    window_query(query, k, all, options, radius_order(all), best, c, none);
    publish(statistics, c);
    return best;
  }
  // One query: no tree, the candidates in increasing lower bound.
  const bounds b(all, options);
  std::vector<std::pair<double, std::size_t>> candidates;
  candidates.reserve(all.size());
  for (std::size_t j = 0; j < all.size(); ++j)
    if (j != query) candidates.emplace_back(b.pair(query, j), j);
  std::sort(candidates.begin(), candidates.end());
  for (const auto& [bound, j] : candidates) {
    const double kth = kth_distance(best, k);
    if (bound > kth) break;
    if (b.refinable() && best.size() == k && b.refined_above(query, j, kth)) continue;
    offer(best, k, as_neighbour(j, exact(all[query], all[j], options.compare, c, none)));
  }
  c.queries = 1;
  publish(statistics, c);
  return best;
}

}  // namespace urbandict::similarity
