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

void merge_pairing::add_block(const std::vector<similarity::prepared>& all, std::size_t first, std::uint32_t offset, const options& o,
                              const progress& p) {
  const std::size_t members = m_members.size();
  if (all.size() - first != members) throw std::invalid_argument("merge_pairing: every member after the block's candidates");
  if (offset < m_next) throw std::invalid_argument("merge_pairing: the blocks in candidate order");
  m_next = offset + static_cast<std::uint32_t>(first);
  if (first == 0) return;
  std::vector<std::uint32_t> candidates(first);
  std::iota(candidates.begin(), candidates.end(), std::uint32_t{0});
  const similarity::candidate_index index(all, candidates, o.compare);
  // As the words' cover scans: past eps by the spectra, within the shape band, the shapes
  // decide, for a structure with few pairs (one more choice matters where there are few).
  const double band = o.held_alignment ? detail::shape_band * o.eps : 0.0;
  const double reach = (o.eps + band) * (1 + detail::bound_slack);
  parallel_for(members, o.threads, p, [&](std::size_t i) {
    thread_local std::vector<std::pair<double, std::uint32_t>> near;
    thread_local std::vector<std::pair<similarity::comparison, std::uint32_t>> in_band;
    thread_local std::vector<std::pair<similarity::comparison, cover_entry>> within;
    in_band.clear();
    within.clear();
    const std::size_t s = first + i;
    member& mine = m_members[i];
    // Once merge_crowd_limit are reached, only a nearer candidate can enter them (an equal
    // bound loses: the blocks come in candidate order), so no other is measured.
    double radius = reach;
    if (mine.reached.size() == merge_crowd_limit) {
      const double last = std::max_element(mine.reached.begin(), mine.reached.end())->first;
      radius = std::min(radius, std::nextafter(last, 0.0));
    }
    index.nearest_within(s, radius, merge_crowd_limit, near);
    for (const auto& [bound, c] : near) {
      const std::uint32_t candidate = offset + c;
      mine.reached.push_back({bound, candidate});
      if (candidate == m_own[i].candidate) continue;
      const similarity::comparison found = similarity::compare(all[c], all[s], o.compare);
      const detail::measured m = detail::judge(all, o, c, s, found);
      if (m.within) within.push_back({found, {m.error, c}});
      else if (band > 0 && found.distance <= o.eps + band && !(m.distance <= o.eps && m.error <= o.eps)) in_band.emplace_back(found, c);
    }
    const auto bound = [&](std::uint32_t c) { return std::lower_bound(near.begin(), near.end(), c, [](const auto& e, std::uint32_t x) { return e.second < x; })->first; };
    // Every pair the spectra accept is held on the shapes now, as the instance will be: a pair
    // the cover chose and the shapes then refused would cost the city a word, since the merge
    // has no mending pass. (Holding only the nearest 16 took 5 860 words on the diverse 100 000
    // city in 4 partitions, against 4 893 holding them all and 4 935 built whole.)
    for (const auto& [found, e] : within) {
      const std::uint32_t c = e.candidate;
      if (!o.held_alignment) {
        mine.within.push_back({bound(c), {e.distance, offset + c}});
        continue;
      }
      const similarity::comparison held = o.held_alignment(c, s, found, false);
      if (held.distance <= o.eps && (!o.admissible || o.admissible(c, s, held))) mine.within.push_back({bound(c), {held.distance, offset + c, true}});
    }
    // Those just past eps while the member has few pairs so far; finish() keeps them if it
    // still has few.
    if (1 + mine.within.size() < detail::band_hungry)
      for (const auto& [found, c] : in_band) {
        const similarity::comparison held = o.held_alignment(c, s, found, false);
        if (held.distance <= o.eps && (!o.admissible || o.admissible(c, s, held))) mine.band.push_back({bound(c), {held.distance, offset + c, true}});
      }
    keep_nearest(mine);
  }, 32, "merging words");
}

void merge_pairing::keep_nearest(member& m) {
  // The merge_crowd_limit least {bound, candidate} of the blocks' nearest so far, as one index
  // of every candidate would have kept them: the pairs of any other go.
  if (m.reached.size() <= merge_crowd_limit) return;
  std::nth_element(m.reached.begin(), m.reached.begin() + merge_crowd_limit - 1, m.reached.end());
  m.reached.resize(merge_crowd_limit);
  const std::pair<double, std::uint32_t> last = *std::max_element(m.reached.begin(), m.reached.end());
  const auto beyond = [&](const reached_pair& r) { return std::pair{r.bound, r.entry.candidate} > last; };
  std::erase_if(m.within, beyond);
  std::erase_if(m.band, beyond);
}

std::vector<std::vector<cover_entry>> merge_pairing::finish() {
  std::vector<std::vector<cover_entry>> out(m_members.size());
  for (std::size_t i = 0; i < m_members.size(); ++i) {
    member& m = m_members[i];
    std::vector<cover_entry> mine{{m_own[i].error, m_own[i].candidate, true}};
    for (const auto& r : m.within) mine.push_back(r.entry);
    if (mine.size() < detail::band_hungry)
      for (const auto& r : m.band) mine.push_back(r.entry);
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
