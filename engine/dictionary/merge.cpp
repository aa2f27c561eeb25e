#include "dictionary/merge.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "core/parallel.hpp"
#include "dictionary/detail/queue.hpp"
#include "dictionary/detail/word_cover.hpp"
#include "similarity/candidate_index.hpp"

namespace urbandict::dictionary {

namespace {

// A structure's pairs come from at most this many candidates, the nearest by their spectral
// bound (the words' cover of one build takes 256: detail::crowd_limit). A partitioned city's
// candidates crowd more than one layer's (every partition offers its words and its queue's),
// and the merge holds, while a partition is paired, the nearest reached of each structure
// (16 bytes each), and every pair it keeps to the end of its cover.
constexpr std::size_t merge_crowd_limit = 128;

}  // namespace

merge_pairing::merge_pairing(std::vector<own_word> own) : m_own(std::move(own)), m_members(m_own.size()) {}

void merge_pairing::check_block(const std::vector<similarity::prepared>& all, std::size_t first) const {
  if (all.size() < first || all.size() - first != m_members.size())
    throw std::invalid_argument("merge_pairing: every member after the block's candidates");
}

void merge_pairing::reach(const std::vector<similarity::prepared>& all, std::size_t first, std::uint32_t offset, const options& o,
                          const progress& p) {
  check_block(all, first);
  if (m_measuring) throw std::invalid_argument("merge_pairing: every block reached before any is measured");
  if (offset < m_next) throw std::invalid_argument("merge_pairing: the blocks reached in candidate order");
  m_next = offset + static_cast<std::uint32_t>(first);
  if (first == 0) return;
  std::vector<std::uint32_t> candidates(first);
  std::iota(candidates.begin(), candidates.end(), std::uint32_t{0});
  const similarity::candidate_index index(all, candidates, o.compare);
  // As the words' cover scans: past eps by the spectra, within the shape band, the shapes
  // decide, for a structure with few pairs (one more choice matters where there are few).
  const double band = o.held_alignment ? detail::shape_band * o.eps : 0.0;
  const double reach = (o.eps + band) * (1 + detail::bound_slack);
  parallel_for(m_members.size(), o.threads, p, [&](std::size_t i) {
    thread_local std::vector<std::pair<double, std::uint32_t>> near;
    std::vector<std::pair<double, std::uint32_t>>& reached = m_members[i].reached;
    // Once merge_crowd_limit are reached, only a nearer candidate can enter them (an equal
    // bound loses: the blocks come in candidate order), so no other is sought.
    double radius = reach;
    if (reached.size() == merge_crowd_limit) radius = std::min(radius, std::nextafter(std::max_element(reached.begin(), reached.end())->first, 0.0));
    index.nearest_within(first + i, radius, merge_crowd_limit, near);
    for (const auto& [bound, c] : near) reached.push_back({bound, offset + c});
    // The merge_crowd_limit least {bound, candidate} of the blocks so far, as one index of
    // every candidate would keep them.
    if (reached.size() > merge_crowd_limit) {
      std::nth_element(reached.begin(), reached.begin() + merge_crowd_limit - 1, reached.end());
      reached.resize(merge_crowd_limit);
    }
  }, 256, "merging words");
}

void merge_pairing::measure(const std::vector<similarity::prepared>& all, std::size_t first, std::uint32_t offset, const options& o,
                            const progress& p) {
  check_block(all, first);
  if (!m_measuring) {
    // The nearest are final: their bounds are not needed again.
    for (member& m : m_members) {
      m.nearest.reserve(m.reached.size());
      for (const auto& r : m.reached) m.nearest.push_back(r.second);
      std::sort(m.nearest.begin(), m.nearest.end());
      std::vector<std::pair<double, std::uint32_t>>().swap(m.reached);
    }
    m_measuring = true;
  }
  m_measured += first;
  if (first == 0) return;
  const double band = o.held_alignment ? detail::shape_band * o.eps : 0.0;
  parallel_for(m_members.size(), o.threads, p, [&](std::size_t i) {
    thread_local std::vector<std::pair<similarity::comparison, std::uint32_t>> in_band;
    thread_local std::vector<std::pair<similarity::comparison, cover_entry>> within;
    in_band.clear();
    within.clear();
    const std::size_t s = first + i;
    member& mine = m_members[i];
    const auto from = std::lower_bound(mine.nearest.begin(), mine.nearest.end(), offset);
    const auto to = std::lower_bound(from, mine.nearest.end(), offset + static_cast<std::uint32_t>(first));
    for (auto at = from; at != to; ++at) {
      if (*at == m_own[i].candidate) continue;
      const std::uint32_t c = *at - offset;
      const similarity::comparison found = similarity::compare(all[c], all[s], o.compare);
      const detail::measured m = detail::judge(all, o, c, s, found);
      if (m.within) within.push_back({found, {m.error, c}});
      else if (band > 0 && found.distance <= o.eps + band && !(m.distance <= o.eps && m.error <= o.eps)) in_band.emplace_back(found, c);
    }
    // Every pair the spectra accept is held on the shapes now, as the instance will be: a pair
    // the cover chose and the shapes then refused would cost the city a word, since the merge
    // has no mending pass. (Holding only the nearest 16 took 5 860 words on the diverse 100 000
    // city in 4 partitions, against 4 893 holding them all and 4 935 built whole.)
    const auto hold = [&](std::uint32_t c, const similarity::comparison& found, std::vector<cover_entry>& into) {
      const similarity::comparison held = o.held_alignment(c, s, found, false);
      if (held.distance <= o.eps && (!o.admissible || o.admissible(c, s, held))) into.push_back({held.distance, offset + c, true});
    };
    for (const auto& [found, e] : within) {
      if (o.held_alignment) hold(e.candidate, found, mine.within);
      else mine.within.push_back({e.distance, offset + e.candidate});
    }
    // Those just past eps while the member has few pairs so far. The pairs only grow from
    // block to block, so a member that has few at the end had few at every block, and every
    // block measured its band: finish() keeps them then, as one block of every candidate would.
    if (1 + mine.within.size() < detail::band_hungry)
      for (const auto& [found, c] : in_band) hold(c, found, mine.band);
  }, 32, "merging words");
}

std::vector<std::vector<cover_entry>> merge_pairing::finish() {
  if (m_measured != m_next) throw std::invalid_argument("merge_pairing: every block reached must be measured once");
  std::vector<std::vector<cover_entry>> out(m_members.size());
  for (std::size_t i = 0; i < m_members.size(); ++i) {
    member& m = m_members[i];
    std::vector<cover_entry> mine{{m_own[i].error, m_own[i].candidate, true}};
    mine.insert(mine.end(), m.within.begin(), m.within.end());
    if (mine.size() < detail::band_hungry) mine.insert(mine.end(), m.band.begin(), m.band.end());
    std::sort(mine.begin(), mine.end(), detail::nearer_first);
    out[i] = std::move(mine);
    m = {};
  }
  return out;
}

std::vector<std::uint32_t> duplicate_of(const std::vector<similarity::prepared>& all, double tolerance, const options& o, const progress& p) {
  const std::size_t n = all.size();
  std::vector<std::uint32_t> everyone(n);
  std::iota(everyone.begin(), everyone.end(), std::uint32_t{0});
  std::vector<std::uint32_t> out = everyone;
  if (n < 2) return out;
  const similarity::candidate_index index(all, everyone, o.compare);
  options within = o;
  within.eps = tolerance;
  within.admissible = nullptr;
  // Per candidate, the lower candidates within the tolerance of it, ascending; then, in
  // candidate order, the first of them that is no duplicate itself.
  std::vector<std::vector<std::uint32_t>> lower(n);
  parallel_for(n, o.threads, p, [&](std::size_t c) {
    thread_local std::vector<std::uint32_t> near;
    index.within(c, tolerance * (1 + detail::bound_slack), near);
    for (const std::uint32_t d : near) {
      if (d >= c) continue;
      const similarity::comparison found = similarity::compare(all[d], all[c], o.compare);
      if (detail::judge(all, within, d, c, found).within) lower[c].push_back(d);
    }
    std::sort(lower[c].begin(), lower[c].end());
  }, 64, "finding duplicate words");
  for (std::size_t c = 0; c < n; ++c)
    for (const std::uint32_t d : lower[c])
      if (out[d] == d) {
        out[c] = d;
        break;
      }
  return out;
}

std::vector<std::uint32_t> merge_cover(const cover_problem& problem, std::vector<std::uint32_t> partitions_words) {
  // Greedy set cover and the partitions' own words, each improved; the fewer words win (the
  // partitions' on a tie), then iterated local search.
  std::vector<std::uint32_t> chosen = improve_cover(problem, greedy_cover(problem));
  std::sort(partitions_words.begin(), partitions_words.end());
  partitions_words.erase(std::unique(partitions_words.begin(), partitions_words.end()), partitions_words.end());
  std::vector<std::uint32_t> own = improve_cover(problem, std::move(partitions_words));
  if (own.size() <= chosen.size()) chosen = std::move(own);
  // As long as discover()'s search on a large layer: 20 iterations a word.
  const int iterations = static_cast<int>(std::min<std::size_t>(200000, 20 * chosen.size() + 2000));
  chosen = improve_cover(problem, iterated_cover(problem, std::move(chosen), iterations));
  if (!is_cover(problem, chosen)) throw std::logic_error("the merge's local search lost a structure's word");
  return chosen;
}

}  // namespace urbandict::dictionary
