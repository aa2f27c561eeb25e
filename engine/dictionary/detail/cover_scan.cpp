#include <algorithm>
#include <atomic>
#include <limits>
#include <numeric>
#include <utility>

#include "core/parallel.hpp"
#include "dictionary/detail/word_cover.hpp"
#include "similarity/neighbours.hpp"

namespace urbandict::dictionary::detail {
namespace {


}  // namespace

void word_cover::gather_queue_words() {
  const std::size_t n = m_all.size();
  m_node_of.assign(n, 0);
  m_own.assign(n, 0);
  m_own_error.assign(n, 0.0);
  for (std::uint32_t s = 0; s < n; ++s)
    if (const klass* k = m_queue.live_class(s)) {
      m_queue_rep.push_back(k->rep);
      m_node_of[k->rep] = k->node;
      for (std::size_t i = 0; i < k->members.size(); ++i) {
        m_own[k->members[i]] = k->rep;
        m_own_error[k->members[i]] = k->errors[i];
      }
    }
  std::sort(m_queue_rep.begin(), m_queue_rep.end());
}

void word_cover::choose_candidates() {
  const std::size_t n = m_all.size();
  // Candidate words: every structure on a layer small enough to measure its whole eps-graph,
  // else the queue's words and the families' representatives (below).
  m_full = m_o.retire && n <= static_cast<std::size_t>(std::max(m_o.full_graph_limit, 0));
  // Families: the class tree cut at a tenth of eps, each family every structure within that
  // of one representative: copies of one shape, near enough. A city repeats its shapes, and a
  // cover of structures can pay a second copy of a word for the copies of a neighbour's shape
  // the first just misses (on the 10 000 tiled city, 72 of 294 words were second copies of
  // shapes already in the dictionary). Families covered whole are the cleaner problem, and
  // their representatives are candidates too: 232 words there without them, 226 with.
  m_families = cut_families(m_out.tree, n, family_share * m_o.eps);
  m_with_families = m_o.retire && !m_full;
  m_candidate_rep = m_full ? std::vector<std::uint32_t>(n) : m_queue_rep;
  if (m_full) std::iota(m_candidate_rep.begin(), m_candidate_rep.end(), 0u);
  if (m_with_families) {
    m_candidate_rep.insert(m_candidate_rep.end(), m_families.representatives.begin(), m_families.representatives.end());
    std::sort(m_candidate_rep.begin(), m_candidate_rep.end());
    m_candidate_rep.erase(std::unique(m_candidate_rep.begin(), m_candidate_rep.end()), m_candidate_rep.end());
  }
  m_out.offered.assign(m_queue_rep.begin(), m_queue_rep.end());
  m_candidate_of.assign(n, none);
  for (std::uint32_t c = 0; c < m_candidate_rep.size(); ++c) m_candidate_of[m_candidate_rep[c]] = c;
  m_candidates = m_candidate_rep.size();
}

void word_cover::scan() {
  const std::size_t n = m_all.size();
  // Every candidate within eps of every structure: the candidates whose lower bound is within
  // eps and the shape band beyond it (the shapes can accept what the spectra put a little past
  // eps), from a k-d tree of the candidates' spectra (similarity::candidate_index), then
  // compare() decides, and the shapes in the band.
  m_cover.assign(n, {});
  if (m_o.retire && m_candidates > 1) {
    const similarity::candidate_index index(m_all, m_candidate_rep, m_o.compare);
    std::atomic<std::size_t> compares{0};
    const double band = m_o.held_alignment ? shape_band * m_o.eps : 0.0;
    const double reach = (m_o.eps + band) * (1 + bound_slack);
    parallel_for(n, m_o.threads, m_p.sub(queue_drained, candidates_scanned), [&](std::size_t s) {
      thread_local std::vector<std::uint32_t> near;
      thread_local std::vector<std::pair<comparison, std::uint32_t>> in_band;  // (its compare(), candidate)
      std::vector<cover_entry> mine;
      std::size_t local = 0;
      auto consider = [&](std::uint32_t c) {
        const std::uint32_t r = m_candidate_rep[c];
        if (r == m_own[s]) { mine.push_back({m_own_error[s], c}); return; }
        ++local;
        const comparison found = similarity::compare(m_all[r], m_all[s], m_o.compare);
        const measured m = judge(m_all, m_o, r, s, found);
        if (m.within) {
          mine.push_back({m.error, c});
        } else if (band > 0 && found.distance <= m_o.eps + band && !(m.distance <= m_o.eps && m.error <= m_o.eps)) {
          in_band.emplace_back(found, c);
        }
      };
      in_band.clear();
      if (m_candidate_of[s] != none) mine.push_back({0.0, m_candidate_of[s]});
      index.nearest_within(s, reach, m_full ? std::numeric_limits<std::size_t>::max() : crowd_limit, near);
      for (const std::uint32_t r : near) consider(m_candidate_of[r]);
      // Just past eps the spectra cannot tell: the shapes decide (at the spectra's angle or the
      // vertices'; and on a small layer also turned, which rescues a pair within 2 % of eps for
      // 80 measurements: the Bubenec plots and buildings at 1 m reach their exact minimum with
      // the turns and take a word more without; on the 10 000 and 100 000 tiled cities they
      // gave one word fewer for a long search). On a large layer only for a structure that
      // has few words to choose from: one more choice matters where there are few.
      if (m_full || mine.size() < band_hungry)
        for (const auto& [found, c] : in_band) {
          const std::uint32_t r = m_candidate_rep[c];
          const comparison held = m_o.held_alignment(r, s, found, m_full);
          if (held.distance <= m_o.eps && (!m_o.admissible || m_o.admissible(r, s, held))) mine.push_back({held.distance, c, true});
        }
      m_cover[s] = std::move(mine);
      compares += local;
    }, 32, "searching words");
    m_queue.count_compares(compares);
  }
}

void word_cover::keep_queue_answers() {
  const std::size_t n = m_all.size();
  for (std::uint32_t s = 0; s < n; ++s) {
    const std::uint32_t c = m_candidate_of[m_own[s]];
    if (std::none_of(m_cover[s].begin(), m_cover[s].end(), [&](const cover_entry& e) { return e.candidate == c; })) m_cover[s].push_back({m_own_error[s], c});
    std::sort(m_cover[s].begin(), m_cover[s].end(), nearer_first);
  }
}

}  // namespace urbandict::dictionary::detail
