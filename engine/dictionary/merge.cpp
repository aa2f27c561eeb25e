#include "dictionary/merge.hpp"

#include <algorithm>
#include <numeric>
#include <stdexcept>

#include "core/parallel.hpp"
#include "dictionary/detail/queue.hpp"
#include "dictionary/detail/word_cover.hpp"
#include "similarity/candidate_index.hpp"

namespace urbandict::dictionary {

merge_pairing::merge_pairing(std::vector<own_word> own) : m_own(std::move(own)), m_members(m_own.size()) {}

void merge_pairing::add_block(const std::vector<similarity::prepared>& all, std::size_t first, std::uint32_t offset, const options& o,
                              const progress& p) {
  const std::size_t members = m_members.size();
  if (all.size() - first != members) throw std::invalid_argument("merge_pairing: every member after the block's candidates");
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
    const std::size_t s = first + i;
    member& mine = m_members[i];
    index.nearest_within(s, reach, detail::crowd_limit, near);
    for (const auto& [bound, c] : near) {
      const std::uint32_t candidate = offset + c;
      mine.reached.push_back({bound, candidate});
      if (candidate == m_own[i].candidate) continue;
      const similarity::comparison found = similarity::compare(all[c], all[s], o.compare);
      const detail::measured m = detail::judge(all, o, c, s, found);
      if (m.within) mine.pairs.push_back({bound, candidate, false, m.error, found});
      else if (band > 0 && found.distance <= o.eps + band && !(m.distance <= o.eps && m.error <= o.eps))
        mine.pairs.push_back({bound, candidate, true, m.error, found});
    }
    keep_nearest(mine);
  }, 32, "merging words");
}

void merge_pairing::keep_nearest(member& m) {
  // The crowd_limit least {bound, candidate} of the blocks' nearest so far, as one index of
  // every candidate would have kept them: the pairs of any other go.
  if (m.reached.size() <= detail::crowd_limit) return;
  std::nth_element(m.reached.begin(), m.reached.begin() + detail::crowd_limit - 1, m.reached.end());
  m.reached.resize(detail::crowd_limit);
  const std::pair<double, std::uint32_t> last = *std::max_element(m.reached.begin(), m.reached.end());
  std::erase_if(m.pairs, [&](const spectral_pair& e) { return std::pair{e.bound, e.candidate} > last; });
}

std::vector<std::vector<cover_entry>> merge_pairing::finish(std::size_t candidates, const options& o, const progress& p) {
  std::vector<std::vector<cover_entry>> out(m_members.size());
  parallel_for(m_members.size(), o.threads, p, [&](std::size_t i) {
    member& m = m_members[i];
    const std::size_t s = candidates + i;
    // Every pair the spectra accept is held on the shapes now, as the instance will be: a pair
    // the cover chose and the shapes then refused would cost the city a word, since the merge
    // has no mending pass. (Holding only the nearest 16 took 5 860 words on the diverse 100 000
    // city in 4 partitions, against 4 893 holding them all and 4 935 built whole.)
    const auto held = [&](const spectral_pair& e, std::vector<cover_entry>& into) {
      const similarity::comparison h = o.held_alignment(e.candidate, s, e.found, false);
      if (h.distance <= o.eps && (!o.admissible || o.admissible(e.candidate, s, h))) into.push_back({h.distance, e.candidate, true});
    };
    std::vector<cover_entry> mine{{m_own[i].error, m_own[i].candidate, true}};
    for (const spectral_pair& e : m.pairs) {
      if (e.band) continue;
      if (o.held_alignment) held(e, mine);
      else mine.push_back({e.error, e.candidate});
    }
    if (mine.size() < detail::band_hungry)
      for (const spectral_pair& e : m.pairs)
        if (e.band) held(e, mine);
    std::sort(mine.begin(), mine.end(), detail::nearer_first);
    out[i] = std::move(mine);
    m = {};
  }, 32, "holding words on the shapes");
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
