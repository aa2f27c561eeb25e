#include "similarity/detail/spectral_bounds.hpp"

#include <algorithm>
#include <complex>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "core/parallel.hpp"

namespace urbandict::similarity::detail {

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

bounds::bounds(const std::vector<prepared>& all, const knn_options& options) : m_all(all), m_o(options.compare) {
  const compare_options& o = m_o;
  m_usable = o.parcel_weight >= 0 && o.building_weight >= 0 && o.height_weight >= 0 && std::isfinite(o.parcel_weight) &&
             std::isfinite(o.building_weight) && std::isfinite(o.height_weight);
  if (all.empty()) return;
  const layout l = lay_out(options);
  m_values.resize(all.size() * m_dims);
  m_tails.resize(all.size() * m_tail);
  m_loss_prefix.resize(all.size());
  m_loss_full.resize(all.size());
  m_rms.resize(all.size());
  // Each structure's row on its own (a partitioned build's merge makes an index for every
  // block of candidates, beside the partition's structures: on one thread, the rows took as
  // long as the queries); the largest taken after, in order.
  parallel_for(all.size(), options.threads, progress(), [&](std::size_t i) { fill(i, l); }, 512);
  for (std::size_t i = 0; i < all.size(); ++i) {
    m_max_rms = std::max(m_max_rms, m_rms[i]);
    if (m_height) m_max_height_feature = std::max(m_max_height_feature, std::abs(m_values[i * m_dims + m_height_at]));
  }
}

namespace {

double interpolation_loss(bool max_norm, std::size_t f, int n) { return max_norm ? 1.0 - std::cos(M_PI * static_cast<double>(f) / n) : 0.0; }

}  // namespace

bounds::layout bounds::lay_out(const knn_options& options) {
  const std::vector<prepared>& all = m_all;
  const compare_options& o = m_o;
  layout l;
  const int n = l.samples = all.front().sig->samples;
  const std::size_t half = l.half = all.front().parcel_spectrum.size();
  const std::size_t bins = l.bins = std::clamp<std::size_t>(static_cast<std::size_t>(std::max(options.prefix_bins, 1)), 1, half);
  const bool max_norm = l.max_norm = o.norm == error_norm::max;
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
  m_eta = interpolation_loss(max_norm, bins - 1, n);
  m_sqrt_wp = std::sqrt(std::max(0.0, o.parcel_weight));
  l.wp = std::max(0.0, o.parcel_weight);
  l.wb = std::max(0.0, o.building_weight);
  l.octaves = std::move(octaves);
  return l;
}

void bounds::fill(std::size_t i, const layout& l) {
  const std::vector<prepared>& all = m_all;
  const compare_options& o = m_o;
  const int n = l.samples;
  const std::size_t half = l.half, bins = l.bins;
  const double wp = l.wp, wb = l.wb;
  const std::vector<std::size_t>& octaves = l.octaves;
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
    const double eta = interpolation_loss(l.max_norm, f, n);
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
  }
  m_rms[i] = std::sqrt(std::max(0.0, (wp * all[i].parcel_energy + wb * all[i].building_energy) / n));
}

void bounds::arrange(const std::vector<std::uint32_t>& order) {
  if (order.size() != m_rms.size()) throw std::logic_error("bounds::arrange: the order must place every structure");
  // Row `slot` takes the row of structure order[slot], in place, one cycle of the permutation
  // at a time: a permuted copy beside the original doubled the tails (two floats a bin and a
  // structure) for a moment, the build's peak at city scale.
  std::vector<bool> placed(order.size(), false);
  auto permuted = [&](auto& v, std::size_t width) {
    if (width == 0) return;
    using value = typename std::remove_reference_t<decltype(v)>::value_type;
    std::fill(placed.begin(), placed.end(), false);
    std::vector<value> held(width);
    const auto at = [&](std::size_t slot) { return v.begin() + static_cast<std::ptrdiff_t>(slot * width); };
    for (std::size_t start = 0; start < order.size(); ++start) {
      if (placed[start]) continue;
      std::copy_n(at(start), width, held.begin());
      std::size_t slot = start;
      for (;;) {
        placed[slot] = true;
        const std::size_t from = order[slot];
        if (from == start) {
          std::copy_n(held.begin(), width, at(slot));
          break;
        }
        std::copy_n(at(from), width, at(slot));
        slot = from;
      }
    }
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

}  // namespace urbandict::similarity::detail
