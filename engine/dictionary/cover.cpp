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

std::vector<std::uint32_t> improve_cover(const cover_problem& problem, std::vector<std::uint32_t> chosen, int rounds) {
  const std::size_t candidates = problem.covers.size();
  std::vector<bool> in(candidates, false);
  for (const std::uint32_t c : chosen) in[c] = true;
  // count[e]: chosen candidates covering e; owner[e]: one of them (the only one when count is 1).
  std::vector<std::uint32_t> count(problem.elements, 0);
  std::vector<std::uint32_t> owner(problem.elements, 0);
  auto rebuild = [&] {
    std::fill(count.begin(), count.end(), 0);
    for (std::uint32_t c = 0; c < candidates; ++c)
      if (in[c])
        for (const std::uint32_t e : problem.covers[c]) {
          ++count[e];
          owner[e] = c;
        }
    // An element covered once must name its only coverer.
    for (std::uint32_t c = 0; c < candidates; ++c)
      if (in[c])
        for (const std::uint32_t e : problem.covers[c])
          if (count[e] == 1) owner[e] = c;
  };
  auto remove_redundant = [&] {
    bool any = false;
    // Smallest first: a candidate covering little is the likeliest to be covered by others.
    std::vector<std::uint32_t> order = marked(in);
    std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return problem.covers[a].size() < problem.covers[b].size(); });
    for (const std::uint32_t c : order) {
      bool redundant = true;
      for (const std::uint32_t e : problem.covers[c])
        if (count[e] <= 1) { redundant = false; break; }
      if (!redundant) continue;
      in[c] = false;
      for (const std::uint32_t e : problem.covers[c]) --count[e];
      any = true;
    }
    return any;
  };
  rebuild();
  remove_redundant();
  rebuild();
  // unique[w]: elements only w covers.
  std::vector<std::uint32_t> unique(candidates, 0), hits(candidates, 0);
  std::vector<std::uint32_t> touched;
  for (int round = 0; round < rounds; ++round) {
    std::fill(unique.begin(), unique.end(), 0);
    for (std::uint32_t e = 0; e < problem.elements; ++e)
      if (count[e] == 1) ++unique[owner[e]];
    bool improved = false;
    for (std::uint32_t c = 0; c < candidates; ++c) {
      if (in[c]) continue;
      // Which chosen words would c make redundant? Those all of whose unique elements it covers.
      touched.clear();
      for (const std::uint32_t e : problem.covers[c])
        if (count[e] == 1) {
          const std::uint32_t w = owner[e];
          if (hits[w]++ == 0) touched.push_back(w);
        }
      std::vector<std::uint32_t> freed;
      for (const std::uint32_t w : touched) {
        if (hits[w] == unique[w]) freed.push_back(w);
        hits[w] = 0;
      }
      // A chosen word with no unique element is redundant already (removed above). Two or
      // more freed: one word fewer at least, once each is checked against the others (two
      // freed words may share an element c does not cover).
      if (freed.size() < 2) continue;
      in[c] = true;
      for (const std::uint32_t e : problem.covers[c]) ++count[e];
      std::vector<std::uint32_t> removed;
      for (const std::uint32_t w : freed) {
        bool removable = true;
        for (const std::uint32_t e : problem.covers[w])
          if (count[e] < 2) { removable = false; break; }
        if (!removable) continue;
        in[w] = false;
        for (const std::uint32_t e : problem.covers[w]) --count[e];
        removed.push_back(w);
      }
      if (removed.size() < 2) {
        // Not an improvement after all: undo.
        for (const std::uint32_t w : removed) {
          in[w] = true;
          for (const std::uint32_t e : problem.covers[w]) ++count[e];
        }
        in[c] = false;
        for (const std::uint32_t e : problem.covers[c]) --count[e];
        continue;
      }
      rebuild();
      remove_redundant();
      rebuild();
      std::fill(unique.begin(), unique.end(), 0);
      for (std::uint32_t e = 0; e < problem.elements; ++e)
        if (count[e] == 1) ++unique[owner[e]];
      improved = true;
    }
    if (!improved) break;
  }
  return marked(in);
}


std::vector<std::uint32_t> recentre_cover(const cover_problem& problem, const std::vector<std::vector<cover_entry>>& near,
                                          const std::vector<double>& weight, std::vector<std::uint32_t> chosen, int rounds) {
  const std::size_t candidates = problem.covers.size();
  constexpr std::uint32_t nobody = std::numeric_limits<std::uint32_t>::max();
  constexpr double far = std::numeric_limits<double>::infinity();
  std::vector<bool> in(candidates, false);
  for (const std::uint32_t c : chosen) in[c] = true;
  std::vector<std::uint32_t> count(problem.elements, 0);
  for (const std::uint32_t c : chosen)
    for (const std::uint32_t e : problem.covers[c]) ++count[e];
  // Per element, its nearest chosen candidate and the distances to the nearest two.
  std::vector<std::uint32_t> first(problem.elements, nobody);
  std::vector<double> d1(problem.elements, far), d2(problem.elements, far);
  auto refresh = [&](std::uint32_t e) {
    first[e] = nobody;
    d1[e] = d2[e] = far;
    for (const cover_entry& x : near[e]) {
      if (!in[x.candidate]) continue;
      if (x.distance < d1[e] || (x.distance == d1[e] && x.candidate < first[e])) {
        d2[e] = d1[e];
        d1[e] = x.distance;
        first[e] = x.candidate;
      } else if (x.distance < d2[e]) {
        d2[e] = x.distance;
      }
    }
  };
  for (std::uint32_t e = 0; e < problem.elements; ++e) refresh(e);
  // The distance of each element from the candidate being weighed (NaN: not covered by it).
  std::vector<double> from_candidate(problem.elements, std::numeric_limits<double>::quiet_NaN());
  std::vector<std::uint32_t> mark(candidates, 0), touched;
  std::vector<char> of_w(problem.elements, 0);  // the elements the chosen candidate being replaced covers
  for (int round = 0; round < rounds; ++round) {
    bool moved = false;
    std::vector<std::uint32_t> order;
    for (std::uint32_t c = 0; c < candidates; ++c)
      if (in[c]) order.push_back(c);
    for (const std::uint32_t w : order) {
      if (!in[w]) continue;
      std::vector<std::uint32_t> only;
      for (const std::uint32_t e : problem.covers[w])
        if (count[e] == 1) only.push_back(e);
      if (only.empty()) continue;
      for (const std::uint32_t e : problem.covers[w]) of_w[e] = 1;
      // The candidates covering every element only w covers.
      touched.clear();
      for (const std::uint32_t e : only)
        for (const cover_entry& x : near[e])
          if (mark[x.candidate]++ == 0) touched.push_back(x.candidate);
      std::sort(touched.begin(), touched.end());
      std::uint32_t best = nobody;
      double best_change = 0;
      for (const std::uint32_t c : touched) {
        const bool fits = mark[c] == only.size() && !in[c];
        mark[c] = 0;
        if (!fits) continue;
        for (const std::uint32_t e : problem.covers[c]) from_candidate[e] = far;
        for (const std::uint32_t e : problem.covers[c])
          for (const cover_entry& x : near[e])
            if (x.candidate == c) { from_candidate[e] = x.distance; break; }
        // What the swap changes: the elements of w lose it, those of c gain c.
        double change = 0;
        for (const std::uint32_t e : problem.covers[w]) {
          const double now = d1[e];
          double next = first[e] == w ? d2[e] : d1[e];
          if (!std::isnan(from_candidate[e])) next = std::min(next, from_candidate[e]);
          change += weight[e] * (next - now);
        }
        for (const std::uint32_t e : problem.covers[c])
          if (!of_w[e]) change += weight[e] * (std::min(d1[e], from_candidate[e]) - d1[e]);
        for (const std::uint32_t e : problem.covers[c]) from_candidate[e] = std::numeric_limits<double>::quiet_NaN();
        if (change < best_change) {
          best_change = change;
          best = c;
        }
      }
      for (const std::uint32_t c : touched) mark[c] = 0;
      for (const std::uint32_t e : problem.covers[w]) of_w[e] = 0;
      if (best == nobody) continue;
      in[w] = false;
      for (const std::uint32_t e : problem.covers[w]) --count[e];
      in[best] = true;
      for (const std::uint32_t e : problem.covers[best]) ++count[e];
      for (const std::uint32_t e : problem.covers[w]) refresh(e);
      for (const std::uint32_t e : problem.covers[best]) refresh(e);
      moved = true;
    }
    if (!moved) break;
  }
  return marked(in);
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


std::vector<std::uint32_t> iterated_cover(const cover_problem& problem, std::vector<std::uint32_t> chosen, int iterations,
                                          const std::vector<std::uint32_t>* site, std::size_t sites, double site_cost) {
  const std::size_t candidates = problem.covers.size();
  if (chosen.size() < 2 || iterations <= 0) return chosen;
  const bool steer = site != nullptr && site_cost > 0;
  std::vector<std::vector<std::uint32_t>> coverers(problem.elements);
  for (std::uint32_t c = 0; c < candidates; ++c)
    for (const std::uint32_t e : problem.covers[c]) coverers[e].push_back(c);
  // The chosen candidates as a list with each one's place in it (removal by swap), so an
  // iteration costs what it touches, not the size of the layer.
  constexpr std::uint32_t out = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> list, place(candidates, out);
  std::vector<std::uint32_t> count(problem.elements, 0);
  std::vector<std::int64_t> words_in(steer ? sites : 0, 0);
  std::int64_t sites_used = 0;
  auto add = [&](std::uint32_t c) {
    place[c] = static_cast<std::uint32_t>(list.size());
    list.push_back(c);
    for (const std::uint32_t e : problem.covers[c]) ++count[e];
    if (steer && words_in[(*site)[c]]++ == 0) ++sites_used;
  };
  auto drop = [&](std::uint32_t c) {
    const std::uint32_t at = place[c];
    list[at] = list.back();
    place[list[at]] = at;
    list.pop_back();
    place[c] = out;
    for (const std::uint32_t e : problem.covers[c]) --count[e];
    if (steer && --words_in[(*site)[c]] == 0) --sites_used;
  };
  // The objective: words, plus site_cost for every site holding one (lambda > 0).
  auto objective = [&] { return static_cast<double>(list.size()) + site_cost * static_cast<double>(sites_used); };
  std::sort(chosen.begin(), chosen.end());
  for (const std::uint32_t c : chosen) add(c);
  std::vector<std::uint32_t> best = chosen;
  double current_cost = objective(), best_cost = current_cost;
  std::mt19937_64 random(0x75726264696374ull);  // fixed: the same problem, the same cover
  std::vector<std::uint32_t> gain(candidates, 0), touched, uncovered, dropped, added, nearby;
  std::vector<std::uint32_t> seen(candidates, 0), fresh(candidates, 0);
  std::uint32_t stamp = 0;
  for (int it = 0; it < iterations && list.size() >= 2; ++it) {
    dropped.clear();
    added.clear();
    // Two nearby words out: one at random, one sharing a structure with it.
    const std::uint32_t w = list[random() % list.size()];
    nearby.clear();
    ++stamp;
    for (const std::uint32_t e : problem.covers[w])
      for (const std::uint32_t c : coverers[e])
        if (place[c] != out && c != w && seen[c] != stamp) {
          seen[c] = stamp;
          nearby.push_back(c);
        }
    std::sort(nearby.begin(), nearby.end());
    drop(w);
    dropped.push_back(w);
    if (!nearby.empty()) {
      const std::uint32_t v = nearby[random() % nearby.size()];
      drop(v);
      dropped.push_back(v);
    }
    // What they alone covered, covered again greedily: most newly covered first (steered: a
    // site already used counts as site_cost more covered), ties at random.
    uncovered.clear();
    for (const std::uint32_t d : dropped)
      for (const std::uint32_t e : problem.covers[d])
        if (count[e] == 0) uncovered.push_back(e);
    std::sort(uncovered.begin(), uncovered.end());
    uncovered.erase(std::unique(uncovered.begin(), uncovered.end()), uncovered.end());
    while (!uncovered.empty()) {
      touched.clear();
      for (const std::uint32_t e : uncovered)
        for (const std::uint32_t c : coverers[e])
          if (gain[c]++ == 0) touched.push_back(c);
      auto score = [&](std::uint32_t c) {
        return static_cast<double>(gain[c]) + (steer && words_in[(*site)[c]] > 0 ? site_cost : 0.0);
      };
      std::uint32_t pick = touched.front();
      std::uint64_t tie = random();
      for (const std::uint32_t c : touched) {
        const std::uint64_t t = random();
        if (score(c) > score(pick) || (score(c) == score(pick) && t < tie)) {
          pick = c;
          tie = t;
        }
      }
      for (const std::uint32_t c : touched) gain[c] = 0;
      add(pick);
      added.push_back(pick);
      fresh[pick] = static_cast<std::uint32_t>(it) + 1;
      std::vector<std::uint32_t> still;
      for (const std::uint32_t e : uncovered)
        if (count[e] == 0) still.push_back(e);
      uncovered.swap(still);
    }
    // Only words sharing a structure with an added one can have become redundant: those, in
    // random order.
    nearby.clear();
    ++stamp;
    for (const std::uint32_t c : added)
      for (const std::uint32_t e : problem.covers[c])
        for (const std::uint32_t o : coverers[e])
          if (place[o] != out && seen[o] != stamp) {
            seen[o] = stamp;
            nearby.push_back(o);
          }
    std::sort(nearby.begin(), nearby.end());
    std::shuffle(nearby.begin(), nearby.end(), random);
    for (const std::uint32_t c : nearby) {
      bool redundant = true;
      for (const std::uint32_t e : problem.covers[c])
        if (count[e] < 2) { redundant = false; break; }
      if (!redundant) continue;
      drop(c);
      if (fresh[c] != static_cast<std::uint32_t>(it) + 1) dropped.push_back(c);  // only what was there before
    }
    const double next_cost = objective();
    if (next_cost <= current_cost) {
      current_cost = next_cost;
      if (current_cost < best_cost) {
        best_cost = current_cost;
        best = list;
        std::sort(best.begin(), best.end());
      }
    } else {
      // Undo, in reverse: the cover as it was (its list order may differ; nothing depends on
      // it but the random picks, which are the same on every run).
      for (const std::uint32_t c : added)
        if (place[c] != out) drop(c);
      for (const std::uint32_t c : dropped)
        if (place[c] == out) add(c);
    }
  }
  return best;
}

}  // namespace urbandict::dictionary
