#include <algorithm>
#include <limits>
#include <random>

#include "dictionary/cover.hpp"

namespace urbandict::dictionary {
namespace {

constexpr std::uint32_t not_chosen = std::numeric_limits<std::uint32_t>::max();

// iterated_cover()'s state: the cover being changed, and what one iteration reads and undoes.
class iterated_search {
public:
  iterated_search(const cover_problem& problem, const std::vector<std::uint32_t>* site, std::size_t sites, double site_cost)
      : m_problem(problem),
        m_candidates(problem.covers.size()),
        m_steer(site != nullptr && site_cost > 0),
        m_site(site),
        m_site_cost(site_cost),
        m_coverers(problem.elements),
        m_place(m_candidates, not_chosen),
        m_count(problem.elements, 0),
        m_words_in(m_steer ? sites : 0, 0),
        m_gain(m_candidates, 0),
        m_seen(m_candidates, 0),
        m_fresh(m_candidates, 0) {
    for (std::uint32_t c = 0; c < m_candidates; ++c)
      for (const std::uint32_t e : problem.covers[c]) m_coverers[e].push_back(c);
  }

  void add(std::uint32_t c) {
    m_place[c] = static_cast<std::uint32_t>(m_list.size());
    m_list.push_back(c);
    for (const std::uint32_t e : m_problem.covers[c]) ++m_count[e];
    if (m_steer && m_words_in[(*m_site)[c]]++ == 0) ++m_sites_used;
  }

  // The search from `chosen` (ascending, every one added): the best cover seen.
  std::vector<std::uint32_t> run(const std::vector<std::uint32_t>& chosen, int iterations) {
    std::vector<std::uint32_t> best = chosen;
    double current_cost = objective(), best_cost = current_cost;
    for (int it = 0; it < iterations && m_list.size() >= 2; ++it) {
      m_dropped.clear();
      m_added.clear();
      drop_two();
      cover_again(it);
      drop_redundant(it);
      const double next_cost = objective();
      if (next_cost <= current_cost) {
        current_cost = next_cost;
        if (current_cost < best_cost) {
          best_cost = current_cost;
          best = m_list;
          std::sort(best.begin(), best.end());
        }
      } else {
        // Undo, in reverse: the cover as it was (its list order may differ; nothing depends on
        // it but the random picks, which are the same on every run).
        for (const std::uint32_t c : m_added)
          if (m_place[c] != not_chosen) drop(c);
        for (const std::uint32_t c : m_dropped)
          if (m_place[c] == not_chosen) add(c);
      }
    }
    return best;
  }

private:
  void drop(std::uint32_t c) {
    const std::uint32_t at = m_place[c];
    m_list[at] = m_list.back();
    m_place[m_list[at]] = at;
    m_list.pop_back();
    m_place[c] = not_chosen;
    for (const std::uint32_t e : m_problem.covers[c]) --m_count[e];
    if (m_steer && --m_words_in[(*m_site)[c]] == 0) --m_sites_used;
  }

  // The objective: words, plus site_cost for every site holding one (lambda > 0).
  double objective() const { return static_cast<double>(m_list.size()) + m_site_cost * static_cast<double>(m_sites_used); }

  void drop_two() {
    // Two nearby words out: one at random, one sharing a structure with it.
    const std::uint32_t w = m_list[m_random() % m_list.size()];
    m_nearby.clear();
    ++m_stamp;
    for (const std::uint32_t e : m_problem.covers[w])
      for (const std::uint32_t c : m_coverers[e])
        if (m_place[c] != not_chosen && c != w && m_seen[c] != m_stamp) {
          m_seen[c] = m_stamp;
          m_nearby.push_back(c);
        }
    std::sort(m_nearby.begin(), m_nearby.end());
    drop(w);
    m_dropped.push_back(w);
    if (!m_nearby.empty()) {
      const std::uint32_t v = m_nearby[m_random() % m_nearby.size()];
      drop(v);
      m_dropped.push_back(v);
  }
  }

  void cover_again(int it) {
    // What they alone covered, covered again greedily: most newly covered first (steered: a
    // site already used counts as site_cost more covered), ties at random.
    m_uncovered.clear();
    for (const std::uint32_t d : m_dropped)
      for (const std::uint32_t e : m_problem.covers[d])
        if (m_count[e] == 0) m_uncovered.push_back(e);
    std::sort(m_uncovered.begin(), m_uncovered.end());
    m_uncovered.erase(std::unique(m_uncovered.begin(), m_uncovered.end()), m_uncovered.end());
    while (!m_uncovered.empty()) {
      m_touched.clear();
      for (const std::uint32_t e : m_uncovered)
        for (const std::uint32_t c : m_coverers[e])
          if (m_gain[c]++ == 0) m_touched.push_back(c);
      auto score = [&](std::uint32_t c) {
        return static_cast<double>(m_gain[c]) + (m_steer && m_words_in[(*m_site)[c]] > 0 ? m_site_cost : 0.0);
      };
      std::uint32_t pick = m_touched.front();
      std::uint64_t tie = m_random();
      for (const std::uint32_t c : m_touched) {
        const std::uint64_t t = m_random();
        if (score(c) > score(pick) || (score(c) == score(pick) && t < tie)) {
          pick = c;
          tie = t;
        }
      }
      for (const std::uint32_t c : m_touched) m_gain[c] = 0;
      add(pick);
      m_added.push_back(pick);
      m_fresh[pick] = static_cast<std::uint32_t>(it) + 1;
      std::vector<std::uint32_t> still;
      for (const std::uint32_t e : m_uncovered)
        if (m_count[e] == 0) still.push_back(e);
      m_uncovered.swap(still);
  }
  }

  void drop_redundant(int it) {
    // Only words sharing a structure with an added one can have become redundant: those, in
    // random order.
    m_nearby.clear();
    ++m_stamp;
    for (const std::uint32_t c : m_added)
      for (const std::uint32_t e : m_problem.covers[c])
        for (const std::uint32_t o : m_coverers[e])
          if (m_place[o] != not_chosen && m_seen[o] != m_stamp) {
            m_seen[o] = m_stamp;
            m_nearby.push_back(o);
          }
    std::sort(m_nearby.begin(), m_nearby.end());
    std::shuffle(m_nearby.begin(), m_nearby.end(), m_random);
    for (const std::uint32_t c : m_nearby) {
      bool redundant = true;
      for (const std::uint32_t e : m_problem.covers[c])
        if (m_count[e] < 2) { redundant = false; break; }
      if (!redundant) continue;
      drop(c);
      if (m_fresh[c] != static_cast<std::uint32_t>(it) + 1) m_dropped.push_back(c);  // only what was there before
  }
  }

  const cover_problem& m_problem;
  const std::size_t m_candidates;
  const bool m_steer;
  const std::vector<std::uint32_t>* m_site;
  const double m_site_cost;
  std::vector<std::vector<std::uint32_t>> m_coverers;
  // The chosen candidates as a list with each one's place in it (removal by swap), so an
  // iteration costs what it touches, not the size of the layer.
  std::vector<std::uint32_t> m_list, m_place;
  std::vector<std::uint32_t> m_count;
  std::vector<std::int64_t> m_words_in;
  std::int64_t m_sites_used = 0;
  std::mt19937_64 m_random{0x75726264696374ull};  // fixed: the same problem, the same cover
  std::vector<std::uint32_t> m_gain, m_touched, m_uncovered, m_dropped, m_added, m_nearby;
  std::vector<std::uint32_t> m_seen, m_fresh;
  std::uint32_t m_stamp = 0;
};

}  // namespace

std::vector<std::uint32_t> iterated_cover(const cover_problem& problem, std::vector<std::uint32_t> chosen, int iterations,
                                          const std::vector<std::uint32_t>* site, std::size_t sites, double site_cost) {
  if (chosen.size() < 2 || iterations <= 0) return chosen;
  iterated_search search(problem, site, sites, site_cost);
  std::sort(chosen.begin(), chosen.end());
  for (const std::uint32_t c : chosen) search.add(c);
  return search.run(chosen, iterations);
}

}  // namespace urbandict::dictionary
