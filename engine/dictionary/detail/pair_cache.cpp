#include "dictionary/detail/queue.hpp"

#include "similarity/sampled_error.hpp"

namespace urbandict::dictionary::detail {

measured judge(const std::vector<similarity::prepared>& all, const options& o, std::size_t word, std::size_t member, const comparison& c) {
  measured m;
  m.distance = c.distance;
  if (c.distance <= o.eps) {
    m.error = similarity::sampled_error(all[word], all[member], c, o.compare);
    m.within = m.error <= o.eps && (!o.admissible || o.admissible(word, member, c));
  }
  return m;
}

comparison queue_run::measure(std::size_t a, std::size_t b) {
  if (++m_compares % check_every == 0) m_p.check();
  return similarity::compare(m_all[a], m_all[b], m_o.compare);
}

std::optional<double> queue_run::error_under(std::size_t word, std::size_t member) {
  if (word == member) return 0.0;
  const measured m = pair(word, member);
  if (!m.within) return std::nullopt;
  return m.error;
}

measured queue_run::pair(std::size_t word, std::size_t member) {
  if (const measured_entry* e = measured_before(word, member)) return {e->distance, e->error, e->within};
  const measured m = judge(m_all, m_o, word, member, aligned(word, member));
  m_measured[member].push_back({m.distance, m.error, static_cast<std::uint32_t>(word), m.within});
  return m;
}

const queue_run::measured_entry* queue_run::measured_before(std::size_t word, std::size_t member) const {
  for (const auto& e : m_measured[member])
    if (e.word == word) return &e;
  return nullptr;
}

const queue_run::aligned_entry* queue_run::aligned_before(std::size_t lo, std::size_t hi) const {
  for (const auto& e : m_aligned[hi])
    if (e.lo == lo) return &e;
  return nullptr;
}

comparison queue_run::aligned(std::size_t a, std::size_t b) {
  const bool forward = m_all[a].sig->structure_id <= m_all[b].sig->structure_id;
  const std::size_t lo = forward ? a : b, hi = forward ? b : a;
  const aligned_entry* known = aligned_before(lo, hi);
  if (known == nullptr) {
    const comparison full = measure(lo, hi);
    auto& list = m_aligned[hi];
    list.push_back({full.distance, full.rotation_deg, full.parcel_term, full.building_term, static_cast<std::uint32_t>(lo), full.mirrored});
    known = &list.back();
  }
  const aligned_entry& k = *known;
  comparison c;
  c.distance = k.distance;
  c.rotation_deg = k.rotation_deg;
  c.parcel_term = k.parcel_term;
  c.building_term = k.building_term;
  c.mirrored = k.mirrored;
  if (!forward && !c.mirrored && c.rotation_deg != 0) c.rotation_deg = 360.0 - c.rotation_deg;
  return c;
}

}  // namespace urbandict::dictionary::detail
