#include "dictionary/cover.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <random>

namespace urbandict::dictionary {
namespace {

// The candidates marked in `in`, ascending.
std::vector<std::uint32_t> marked(const std::vector<bool>& in) {
  std::vector<std::uint32_t> out;
  for (std::uint32_t c = 0; c < in.size(); ++c)
    if (in[c]) out.push_back(c);
  return out;
}

}  // namespace

std::vector<std::uint32_t> greedy_cover(const cover_problem& problem) {
  std::vector<bool> covered(problem.elements, false);
  std::size_t left = problem.elements;
  // (gain, -candidate): the largest gain first, then the lowest index.
  std::priority_queue<std::pair<std::size_t, std::int64_t>> queue;
  for (std::uint32_t c = 0; c < problem.covers.size(); ++c)
    if (!problem.covers[c].empty()) queue.emplace(problem.covers[c].size(), -static_cast<std::int64_t>(c));
  std::vector<std::uint32_t> chosen;
  while (left > 0 && !queue.empty()) {
    const auto [stale_gain, negative] = queue.top();
    queue.pop();
    const auto c = static_cast<std::uint32_t>(-negative);
    std::size_t gain = 0;
    for (const std::uint32_t e : problem.covers[c]) gain += covered[e] ? 0 : 1;
    if (gain == 0) continue;
    // Lazy: gains only shrink, so a candidate whose fresh gain still leads is the best.
    if (!queue.empty() && (gain < queue.top().first || (gain == queue.top().first && negative < queue.top().second))) {
      queue.emplace(gain, negative);
      continue;
    }
    chosen.push_back(c);
    for (const std::uint32_t e : problem.covers[c])
      if (!covered[e]) {
        covered[e] = true;
        --left;
      }
  }
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

bool is_cover(const cover_problem& problem, const std::vector<std::uint32_t>& chosen) {
  std::vector<bool> covered(problem.elements, false);
  for (const std::uint32_t c : chosen)
    for (const std::uint32_t e : problem.covers[c]) covered[e] = true;
  return std::all_of(covered.begin(), covered.end(), [](bool b) { return b; });
}

std::vector<std::uint32_t> complete_cover(const cover_problem& problem, std::vector<std::uint32_t> chosen) {
  std::vector<bool> covered(problem.elements, false);
  for (const std::uint32_t c : chosen)
    for (const std::uint32_t e : problem.covers[c]) covered[e] = true;
  // The rest is a smaller set cover problem: the same candidates on the uncovered elements.
  cover_problem rest;
  rest.elements = problem.elements;
  rest.covers.resize(problem.covers.size());
  for (std::uint32_t c = 0; c < problem.covers.size(); ++c)
    for (const std::uint32_t e : problem.covers[c])
      if (!covered[e]) rest.covers[c].push_back(e);
  for (const std::uint32_t c : greedy_cover(rest)) chosen.push_back(c);
  std::sort(chosen.begin(), chosen.end());
  chosen.erase(std::unique(chosen.begin(), chosen.end()), chosen.end());
  return chosen;
}

namespace {

// improve_cover()'s state: the chosen candidates (m_in); per element, how many of them cover it
// (m_count) and one that does (m_owner: the only one when it is covered once); per chosen
// candidate, the elements only it covers (m_unique).
class swap_search {
public:
  swap_search(const cover_problem& problem, const std::vector<std::uint32_t>& chosen)
      : m_problem(problem), m_candidates(problem.covers.size()), m_in(m_candidates, false), m_count(problem.elements, 0),
        m_owner(problem.elements, 0), m_unique(m_candidates, 0), m_hits(m_candidates, 0) {
    for (const std::uint32_t c : chosen) m_in[c] = true;
  }

  void rebuild() {
    std::fill(m_count.begin(), m_count.end(), 0);
    for (std::uint32_t c = 0; c < m_candidates; ++c)
      if (m_in[c])
        for (const std::uint32_t e : m_problem.covers[c]) {
          ++m_count[e];
          m_owner[e] = c;
        }
    // An element covered once must name its only coverer.
    for (std::uint32_t c = 0; c < m_candidates; ++c)
      if (m_in[c])
        for (const std::uint32_t e : m_problem.covers[c])
          if (m_count[e] == 1) m_owner[e] = c;
  }

  bool remove_redundant() {
    bool any = false;
    // Smallest first: a candidate covering little is the likeliest to be covered by others.
    std::vector<std::uint32_t> order = marked(m_in);
    std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return m_problem.covers[a].size() < m_problem.covers[b].size(); });
    for (const std::uint32_t c : order) {
      bool redundant = true;
      for (const std::uint32_t e : m_problem.covers[c])
        if (m_count[e] <= 1) { redundant = false; break; }
      if (!redundant) continue;
      m_in[c] = false;
      for (const std::uint32_t e : m_problem.covers[c]) --m_count[e];
      any = true;
    }
    return any;
  }

  // One round: each candidate not chosen tried in index order as a swap for two or more
  // chosen ones; whether any was made.
  bool round() {
    count_unique();
    bool improved = false;
    for (std::uint32_t c = 0; c < m_candidates; ++c) {
      if (m_in[c]) continue;
      if (swap_in(c)) improved = true;
    }
    return improved;
  }

  std::vector<std::uint32_t> chosen() const { return marked(m_in); }

private:
  void count_unique() {
    std::fill(m_unique.begin(), m_unique.end(), 0);
    for (std::uint32_t e = 0; e < m_problem.elements; ++e)
      if (m_count[e] == 1) ++m_unique[m_owner[e]];
  }

  // c in for the chosen candidates it makes redundant, when they are two or more.
  bool swap_in(std::uint32_t c) {
    // Which chosen words would c make redundant? Those all of whose unique elements it covers.
    m_touched.clear();
    for (const std::uint32_t e : m_problem.covers[c])
      if (m_count[e] == 1) {
        const std::uint32_t w = m_owner[e];
        if (m_hits[w]++ == 0) m_touched.push_back(w);
      }
    std::vector<std::uint32_t> freed;
    for (const std::uint32_t w : m_touched) {
      if (m_hits[w] == m_unique[w]) freed.push_back(w);
      m_hits[w] = 0;
    }
    // A chosen word with no unique element is redundant already (removed above). Two or
    // more freed: one word fewer at least, once each is checked against the others (two
    // freed words may share an element c does not cover).
    if (freed.size() < 2) return false;
    m_in[c] = true;
    for (const std::uint32_t e : m_problem.covers[c]) ++m_count[e];
    std::vector<std::uint32_t> removed;
    for (const std::uint32_t w : freed) {
      bool removable = true;
      for (const std::uint32_t e : m_problem.covers[w])
        if (m_count[e] < 2) { removable = false; break; }
      if (!removable) continue;
      m_in[w] = false;
      for (const std::uint32_t e : m_problem.covers[w]) --m_count[e];
      removed.push_back(w);
    }
    if (removed.size() < 2) {
      // Not an improvement after all: undo.
      for (const std::uint32_t w : removed) {
        m_in[w] = true;
        for (const std::uint32_t e : m_problem.covers[w]) ++m_count[e];
      }
      m_in[c] = false;
      for (const std::uint32_t e : m_problem.covers[c]) --m_count[e];
      return false;
    }
    rebuild();
    remove_redundant();
    rebuild();
    count_unique();
    return true;
  }

  const cover_problem& m_problem;
  const std::size_t m_candidates;
  std::vector<bool> m_in;
  std::vector<std::uint32_t> m_count, m_owner;
  std::vector<std::uint32_t> m_unique, m_hits;
  std::vector<std::uint32_t> m_touched;
};

constexpr std::uint32_t nobody = std::numeric_limits<std::uint32_t>::max();
constexpr double far = std::numeric_limits<double>::infinity();

// recentre_cover()'s state: the chosen candidates; per element, how many of them cover it, its
// nearest chosen candidate and the distances to the nearest two.
class recentring {
public:
  recentring(const cover_problem& problem, const std::vector<std::vector<cover_entry>>& near, const std::vector<double>& weight,
             const std::vector<std::uint32_t>& chosen)
      : m_problem(problem), m_near(near), m_weight(weight), m_candidates(problem.covers.size()), m_in(m_candidates, false),
        m_count(problem.elements, 0), m_first(problem.elements, nobody), m_d1(problem.elements, far), m_d2(problem.elements, far),
        m_from_candidate(problem.elements, std::numeric_limits<double>::quiet_NaN()), m_mark(m_candidates, 0), m_of_w(problem.elements, 0) {
    for (const std::uint32_t c : chosen) m_in[c] = true;
    for (const std::uint32_t c : chosen)
      for (const std::uint32_t e : problem.covers[c]) ++m_count[e];
    for (std::uint32_t e = 0; e < problem.elements; ++e) refresh(e);
  }

  // One round over the chosen candidates in index order; whether any moved.
  bool round() {
    bool moved = false;
    std::vector<std::uint32_t> order;
    for (std::uint32_t c = 0; c < m_candidates; ++c)
      if (m_in[c]) order.push_back(c);
    for (const std::uint32_t w : order) {
      if (!m_in[w]) continue;
      if (recentre(w)) moved = true;
    }
    return moved;
  }

  std::vector<std::uint32_t> chosen() const { return marked(m_in); }

private:
  void refresh(std::uint32_t e) {
    m_first[e] = nobody;
    m_d1[e] = m_d2[e] = far;
    for (const cover_entry& x : m_near[e]) {
      if (!m_in[x.candidate]) continue;
      if (x.distance < m_d1[e] || (x.distance == m_d1[e] && x.candidate < m_first[e])) {
        m_d2[e] = m_d1[e];
        m_d1[e] = x.distance;
        m_first[e] = x.candidate;
      } else if (x.distance < m_d2[e]) {
        m_d2[e] = x.distance;
      }
    }
  }

  // w replaced by the candidate covering every element only w covers that lowers the sum most,
  // if one does.
  bool recentre(std::uint32_t w) {
    std::vector<std::uint32_t> only;
    for (const std::uint32_t e : m_problem.covers[w])
      if (m_count[e] == 1) only.push_back(e);
    if (only.empty()) return false;
    for (const std::uint32_t e : m_problem.covers[w]) m_of_w[e] = 1;
    // The candidates covering every element only w covers.
    m_touched.clear();
    for (const std::uint32_t e : only)
      for (const cover_entry& x : m_near[e])
        if (m_mark[x.candidate]++ == 0) m_touched.push_back(x.candidate);
    std::sort(m_touched.begin(), m_touched.end());
    std::uint32_t best = nobody;
    double best_change = 0;
    for (const std::uint32_t c : m_touched) {
      const bool fits = m_mark[c] == only.size() && !m_in[c];
      m_mark[c] = 0;
      if (!fits) continue;
      const double change = change_of(c, w);
      if (change < best_change) {
        best_change = change;
        best = c;
      }
    }
    for (const std::uint32_t c : m_touched) m_mark[c] = 0;
    for (const std::uint32_t e : m_problem.covers[w]) m_of_w[e] = 0;
    if (best == nobody) return false;
    m_in[w] = false;
    for (const std::uint32_t e : m_problem.covers[w]) --m_count[e];
    m_in[best] = true;
    for (const std::uint32_t e : m_problem.covers[best]) ++m_count[e];
    for (const std::uint32_t e : m_problem.covers[w]) refresh(e);
    for (const std::uint32_t e : m_problem.covers[best]) refresh(e);
    return true;
  }

  // What replacing w by c changes in the weighted sum.
  double change_of(std::uint32_t c, std::uint32_t w) {
    for (const std::uint32_t e : m_problem.covers[c]) m_from_candidate[e] = far;
    for (const std::uint32_t e : m_problem.covers[c])
      for (const cover_entry& x : m_near[e])
        if (x.candidate == c) { m_from_candidate[e] = x.distance; break; }
    // What the swap changes: the elements of w lose it, those of c gain c.
    double change = 0;
    for (const std::uint32_t e : m_problem.covers[w]) {
      const double now = m_d1[e];
      double next = m_first[e] == w ? m_d2[e] : m_d1[e];
      if (!std::isnan(m_from_candidate[e])) next = std::min(next, m_from_candidate[e]);
      change += m_weight[e] * (next - now);
    }
    for (const std::uint32_t e : m_problem.covers[c])
      if (!m_of_w[e]) change += m_weight[e] * (std::min(m_d1[e], m_from_candidate[e]) - m_d1[e]);
    for (const std::uint32_t e : m_problem.covers[c]) m_from_candidate[e] = std::numeric_limits<double>::quiet_NaN();
    return change;
  }

  const cover_problem& m_problem;
  const std::vector<std::vector<cover_entry>>& m_near;
  const std::vector<double>& m_weight;
  const std::size_t m_candidates;
  std::vector<bool> m_in;
  std::vector<std::uint32_t> m_count;
  std::vector<std::uint32_t> m_first;
  std::vector<double> m_d1, m_d2;
  // The distance of each element from the candidate being weighed (NaN: not covered by it).
  std::vector<double> m_from_candidate;
  std::vector<std::uint32_t> m_mark, m_touched;
  std::vector<char> m_of_w;  // the elements the chosen candidate being replaced covers
};

}  // namespace

std::vector<std::uint32_t> improve_cover(const cover_problem& problem, std::vector<std::uint32_t> chosen, int rounds) {
  swap_search search(problem, chosen);
  search.rebuild();
  search.remove_redundant();
  search.rebuild();
  for (int round = 0; round < rounds; ++round)
    if (!search.round()) break;
  return search.chosen();
}

std::vector<std::uint32_t> recentre_cover(const cover_problem& problem, const std::vector<std::vector<cover_entry>>& near,
                                          const std::vector<double>& weight, std::vector<std::uint32_t> chosen, int rounds) {
  recentring search(problem, near, weight, chosen);
  for (int round = 0; round < rounds; ++round)
    if (!search.round()) break;
  return search.chosen();
}

std::vector<std::uint32_t> reseat_cover(const cover_problem& problem, std::vector<std::uint32_t> chosen,
                                        const std::vector<std::uint32_t>& site, std::size_t sites) {
  const std::size_t candidates = problem.covers.size();
  std::vector<bool> in(candidates, false);
  std::vector<std::int64_t> words_in(sites, 0);
  std::vector<std::uint32_t> count(problem.elements, 0);
  for (const std::uint32_t c : chosen) {
    in[c] = true;
    ++words_in[site[c]];
    for (const std::uint32_t e : problem.covers[c]) ++count[e];
  }
  // Which candidates cover an element, to find replacements.
  std::vector<std::vector<std::uint32_t>> coverers(problem.elements);
  for (std::uint32_t c = 0; c < candidates; ++c)
    for (const std::uint32_t e : problem.covers[c]) coverers[e].push_back(c);
  std::vector<std::uint32_t> order = chosen;
  std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return words_in[site[a]] < words_in[site[b]]; });
  std::vector<std::uint32_t> mark(candidates, 0);
  for (const std::uint32_t w : order) {
    if (!in[w]) continue;
    std::vector<std::uint32_t> only;
    for (const std::uint32_t e : problem.covers[w])
      if (count[e] == 1) only.push_back(e);
    const std::int64_t here = words_in[site[w]] - 1;  // the other words in w's site
    std::uint32_t best = w;
    std::int64_t best_words = here;
    if (only.empty()) continue;  // redundant words were removed before; nothing to gain
    // Candidates covering every element only w covers: count how many of them each covers.
    std::vector<std::uint32_t> touched;
    for (const std::uint32_t e : only)
      for (const std::uint32_t c : coverers[e])
        if (mark[c]++ == 0) touched.push_back(c);
    for (const std::uint32_t c : touched) {
      if (mark[c] == only.size() && !in[c] && c != w) {
        const std::int64_t there = words_in[site[c]] - (site[c] == site[w] ? 1 : 0);
        if (there > best_words || (there == best_words && best != w && c < best)) {
          best = c;
          best_words = there;
        }
      }
    }
    for (const std::uint32_t c : touched) mark[c] = 0;
    if (best == w) continue;
    in[w] = false;
    --words_in[site[w]];
    for (const std::uint32_t e : problem.covers[w]) --count[e];
    in[best] = true;
    ++words_in[site[best]];
    for (const std::uint32_t e : problem.covers[best]) ++count[e];
  }
  return marked(in);
}

}  // namespace urbandict::dictionary
