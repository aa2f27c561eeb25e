#include <algorithm>
#include <stdexcept>
#include <utility>

#include "dictionary/detail/word_cover.hpp"

namespace urbandict::dictionary::detail {

void word_cover::choose_cover() {
  const std::size_t n = m_all.size();
  // The words: the queue's classes, improved by local search; and greedy set cover, improved
  // the same way. The fewer words win (the queue's on a tie).
  for (const std::uint32_t r : m_queue_rep) m_queue_words.push_back(m_candidate_of[r]);
  m_chosen = m_queue_words;
  const std::size_t per_word = m_full ? 200 : 20;
  if (!m_o.retire) return;
  const cover_problem problem = problem_of_cover();
  auto from_queue = improve_cover(problem, m_queue_words);
  auto from_greedy = improve_cover(problem, greedy_cover(problem));
  m_chosen = from_greedy.size() < from_queue.size() ? std::move(from_greedy) : std::move(from_queue);
  if (m_full || m_with_families) {
    auto from_families = improve_cover(problem, cover_families(problem));
    if (from_families.size() < m_chosen.size()) m_chosen = std::move(from_families);
  }
  // Then iterated local search; its length grows with the layer, bounded so a large
  // layer's run stays dominated by its measuring, not by this.
  // (On the whole eps-graph of a small layer a long search pays; on the queue's words of a
  // large one, whose words cover hundreds of structures each, it found no word more.)
  const int iterations = static_cast<int>(std::min<std::size_t>(200000, per_word * m_chosen.size() + 2000));
  m_chosen = improve_cover(problem, iterated_cover(problem, std::move(m_chosen), iterations));
  m_chosen = steered(problem, std::move(m_chosen), iterations);
  // Among covers of as many words, one whose words lie nearer their structures: each
  // structure weighed by its mean radius, since a structure's IoU falls with its error over
  // its size, and the area-weighted IoU counts it by its area.
  if (!(m_o.lambda > 0)) {
    std::vector<double> weight(n);
    for (std::uint32_t s = 0; s < n; ++s) weight[s] = m_all[s].sig->mean_radius;
    m_chosen = recentre_cover(problem, m_cover, weight, std::move(m_chosen));
  }
  if (!is_cover(problem, m_chosen)) throw std::logic_error("the local search lost a structure's word");
}

cover_problem word_cover::problem_of_cover() const {
  const std::size_t n = m_all.size();
  cover_problem problem;
  problem.elements = n;
  problem.covers.resize(m_candidates);
  for (std::uint32_t s = 0; s < n; ++s)
    for (const auto& e : m_cover[s]) problem.covers[e.candidate].push_back(s);
  return problem;
}

// With lambda > 0, words traded against sites: a site costs lambda / (1 - lambda) words
// (capped at 4), so at lambda 0.5 a word more is worth a site less; then words move into
// sites that hold more words. With lambda 0, `chosen` as it is.
std::vector<std::uint32_t> word_cover::steered(const cover_problem& problem, std::vector<std::uint32_t> chosen, int iterations) {
  if (!(m_o.lambda > 0)) return chosen;
  const std::size_t candidates = m_candidate_rep.size();
  std::vector<std::uint32_t> site(candidates);
  for (std::uint32_t c = 0; c < candidates; ++c) site[c] = m_queue.cluster_of(m_candidate_rep[c]);
  const double site_cost = std::min(4.0, m_o.lambda / std::max(1e-9, 1 - m_o.lambda));
  chosen = iterated_cover(problem, std::move(chosen), iterations, &site, m_all.size(), site_cost);
  return reseat_cover(problem, std::move(chosen), site, m_all.size());
}

// The families' own set cover: family g is covered by candidate c when every member of g has
// c within eps; solved as the structures' is (greedy, local search), on a problem a hundred
// times smaller, then completed on the structures for any family no one candidate covers whole.
std::vector<std::uint32_t> word_cover::cover_families(const cover_problem& structures) const {
  cover_problem problem;
  problem.elements = m_families.members.size();
  problem.covers.resize(m_candidates);
  std::vector<std::uint32_t> hits(m_candidates, 0), touched;
  for (std::uint32_t g = 0; g < m_families.members.size(); ++g) {
    touched.clear();
    for (const std::uint32_t s : m_families.members[g])
      for (const cover_entry& e : m_cover[s])
        if (hits[e.candidate]++ == 0) touched.push_back(e.candidate);
    for (const std::uint32_t c : touched) {
      if (hits[c] == m_families.members[g].size()) problem.covers[c].push_back(g);
      hits[c] = 0;
    }
  }
  std::vector<std::uint32_t> chosen = improve_cover(problem, greedy_cover(problem));
  // As many iterations as a small layer gets while the families are as few; on a diverse
  // city, where nearly every structure is a family of its own, as many as a large one.
  const std::size_t per_word = m_families.members.size() <= static_cast<std::size_t>(std::max(m_o.full_graph_limit, 0)) ? 200 : 20;
  const int iterations = static_cast<int>(std::min<std::size_t>(200000, per_word * chosen.size() + 2000));
  chosen = improve_cover(problem, iterated_cover(problem, std::move(chosen), iterations));
  return complete_cover(structures, std::move(chosen));
}

}  // namespace urbandict::dictionary::detail
