#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <utility>

#include "core/parallel.hpp"
#include "dictionary/detail/word_cover.hpp"
#include "similarity/sampled_error.hpp"

namespace urbandict::dictionary::detail {
namespace {

constexpr int mending_rounds = 8;
// Pairs of a structure measured on the shapes when one of its pairs fails: on the diverse
// 10 000-plot city (distort 0.05, eps 1 m) 32 gave the words that all of them give (522),
// 8 one more; at 100 000 plots, all of them were 7.7 M measurements.
constexpr std::size_t mending_budget = 32;

}  // namespace

// Every structure under its nearest chosen word whose shapes hold it. The cover's pairs
// are the spectra's estimate; the nearest chosen word of each structure is measured on the
// shapes now, and a pair that fails leaves the cover problem, whose cover is then mended
// (completed, then improved) around it, until every structure's nearest word holds it or
// the rounds run out (then settle_shape_failures moves it, or makes it a word).
void word_cover::mend() {
  const std::size_t n = m_all.size();
  m_held.assign(n, comparison{});
  m_held_by.assign(n, none);
  m_alive.assign(m_candidates, false);
  for (int round = 0;; ++round) {
    std::fill(m_alive.begin(), m_alive.end(), false);
    for (const std::uint32_t c : m_chosen) m_alive[c] = true;
    std::atomic<std::size_t> failures{0}, checks{0};
    parallel_for(n, m_o.threads, m_p, [&](std::size_t s) { hold(s, failures, checks); });
    m_queue.count_compares(checks);
    m_out.stats.shape_mended += failures;
    if (failures == 0 || !m_o.retire || round + 1 == mending_rounds) break;
    const cover_problem problem = problem_of_cover();
    m_chosen = complete_cover(problem, std::move(m_chosen));
    m_chosen = improve_cover(problem, std::move(m_chosen));
  }
}

void word_cover::hold(std::size_t s, std::atomic<std::size_t>& failures, std::atomic<std::size_t>& checks) {
  auto& entries = m_cover[s];
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const std::uint32_t c = entries[i].candidate;
    if (!m_alive[c]) continue;
    if (m_held_by[s] == c) return;
    const comparison a = instance_under(m_candidate_rep[c], s);
    ++checks;
    if (a.distance <= m_o.eps && (!m_o.admissible || m_o.admissible(m_candidate_rep[c], s, a))) {
      m_held[s] = a;
      m_held_by[s] = c;
      return;
    }
    // The shapes refuse what the spectra accepted: the pair is no longer a cover pair.
    if (!m_o.held_alignment) throw std::logic_error("an instance came out beyond eps");
    entries.erase(entries.begin() + static_cast<std::ptrdiff_t>(i--));
    ++failures;
    // Where the spectra misjudged one of its pairs they may have misjudged the others: the
    // nearest of them are measured on the shapes now, so the mended cover rests on what
    // holds (a round per failed pair, one pair at a time, left structures without a word
    // at the end).
    std::size_t kept = 0, measured_here = 0;
    for (std::size_t j = 0; j < entries.size(); ++j) {
      cover_entry e = entries[j];
      if (!e.held && m_candidate_rep[e.candidate] != s && measured_here++ < mending_budget) {
        const comparison h = instance_under(m_candidate_rep[e.candidate], s, false);
        ++checks;
        if (!(h.distance <= m_o.eps) || (m_o.admissible && !m_o.admissible(m_candidate_rep[e.candidate], s, h))) {
          ++failures;
          continue;
        }
        e.distance = h.distance;
        e.held = true;
      }
      entries[kept++] = e;
    }
    entries.resize(kept);
    std::sort(entries.begin(), entries.end(), nearer_first);
    i = static_cast<std::size_t>(-1);  // from the nearest again
  }
}

comparison word_cover::instance_under(std::size_t r, std::size_t s, bool turns) const {
  if (r == s) return comparison{};
  comparison c = similarity::compare(m_all[r], m_all[s], m_o.compare);
  if (m_o.held_alignment) return m_o.held_alignment(r, s, c, turns);
  c.distance = similarity::sampled_error(m_all[r], m_all[s], c, m_o.compare);
  return c;
}

}  // namespace urbandict::dictionary::detail
