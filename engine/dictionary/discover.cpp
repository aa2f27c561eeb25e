#include "dictionary/discover.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <exception>
#include <iterator>
#include <limits>
#include <mutex>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <thread>
#include <unordered_map>

#include "core/parallel.hpp"
#include "core/stage_clock.hpp"
#include "dictionary/cover.hpp"
#include "similarity/neighbours.hpp"
#include "similarity/sampled_error.hpp"

namespace urbandict::dictionary {
namespace {

using similarity::comparison;

constexpr std::uint32_t none = std::numeric_limits<std::uint32_t>::max();
constexpr std::uint32_t dead = std::numeric_limits<std::uint32_t>::max();  // a slot's stamp once merged away
constexpr std::size_t check_every = 256;
// Where discovery's progress stands after each of its stages: the neighbour search, the queue,
// then the words' search (its scan of the candidates, then the cover and its mending). Each is
// its measured share of the time (the report's dictionary_neighbours_s, dictionary_queue_s,
// dictionary_scan_s...; scripts/progress_shares.py), much the same on the sample cities and on
// cities of 10 000 structures: the mean of the two.
constexpr double searched_neighbours = 0.54;
constexpr double queue_drained = 0.565;
constexpr double candidates_scanned = 0.875;

// compare() is computed in double from single-precision spectra; a pair whose distance comes
// out a hair above eps through that rounding is still within it. Bounds that prune candidates
// keep this much room so they never drop a pair compare() would accept.
constexpr double bound_slack = 1e-6;

struct klass {
  std::uint32_t rep = 0;
  std::vector<std::uint32_t> members;   // ascending
  std::vector<double> errors;           // members' distances to rep
  double max_error = 0, sum_error = 0;
  std::vector<std::uint32_t> neighbours;  // class slots (may be stale: resolve with find)
  std::int64_t node = 0;
};

struct cluster {
  std::vector<std::uint32_t> members;
  double sx = 0, sy = 0;
  double radius = 0;
  std::vector<std::uint32_t> neighbours;
  std::int64_t words = 0;
};

struct operation {
  double key = 0;
  bool join = false;
  std::uint32_t a = 0, b = 0;
  std::uint32_t va = 0, vb = 0;
  bool evaluated = false;
};

// Smallest key first; merges before joins at equal keys; then by slots: a fixed order.
struct later {
  bool operator()(const operation& x, const operation& y) const {
    if (x.key != y.key) return x.key > y.key;
    if (x.join != y.join) return x.join;
    if (x.a != y.a) return x.a > y.a;
    return x.b > y.b;
  }
};

// The queue's heap: four children a node, not two. At city scale it holds millions of entries
// (2.6 M at 100 000 structures, most of them stale by the time they come up), and a binary
// heap's pop walks some 21 levels of it, nearly each a cache miss; four children to a node
// halve the levels, and the four sit in two cache lines. Pops come out in the same order as
// from std::priority_queue with the same `Later`: the order is total on every live entry.
template <class T, class Later>
class four_ary_heap {
public:
  bool empty() const { return m_items.empty(); }
  const T& top() const { return m_items.front(); }
  void push(const T& x) {
    m_items.push_back(x);
    sift_up(m_items.size() - 1);
  }
  void pop() {
    const T last = m_items.back();
    m_items.pop_back();
    if (!m_items.empty()) sift_down(0, last);
  }
  std::size_t size() const { return m_items.size(); }
  // Adds many at once, then restores the heap bottom-up (linear, where pushing each is n log n).
  void push_all(const std::vector<T>& xs) {
    m_items.insert(m_items.end(), xs.begin(), xs.end());
    heapify();
  }
  // Drops every entry `gone` says is (linear); the others keep their order.
  template <class Gone>
  void remove_if(Gone&& gone) {
    m_items.erase(std::remove_if(m_items.begin(), m_items.end(), gone), m_items.end());
    heapify();
  }

private:
  void heapify() {
    if (m_items.size() < 2) return;
    for (std::size_t i = (m_items.size() - 2) / 4 + 1; i-- > 0;) sift_down(i, m_items[i]);
  }
  void sift_up(std::size_t i) {
    const T x = m_items[i];
    while (i > 0) {
      const std::size_t parent = (i - 1) / 4;
      if (!Later()(m_items[parent], x)) break;
      m_items[i] = m_items[parent];
      i = parent;
    }
    m_items[i] = x;
  }
  void sift_down(std::size_t i, const T x) {
    const std::size_t n = m_items.size();
    for (;;) {
      const std::size_t first = 4 * i + 1;
      if (first >= n) break;
      std::size_t best = first;
      for (std::size_t c = first + 1; c < std::min(first + 4, n); ++c)
        if (Later()(m_items[best], m_items[c])) best = c;
      if (!Later()(x, m_items[best])) break;
      m_items[i] = m_items[best];
      i = best;
    }
    m_items[i] = x;
  }

  std::vector<T> m_items;
};

// Families are cut from the class tree at this share of eps (finish()).
constexpr double family_share = 0.1;

// The spectra's sampled error is the search's estimate; what a member is held to is its error
// measured on the shapes (options::held_alignment). The two part by up to 0.4 m on two copies
// of one shape (the word's rays turned by interpolation, which blurs a radial edge), and more on
// distorted shapes, where the rotation fitted to the vertices can do much better than the
// spectra's, so the words' cover measures on the shapes every pair the spectra refuse whose
// compare() distance is beyond eps by no more than this share of it: as far as the exact
// minimum's eps-graph is measured (tests/bench/eps_graph.cpp). On the diverse 10 000-plot city
// (distort 0.05, eps 1 m) a tenth of eps took 586 words, a quarter 571, against a minimum of 560.
constexpr double shape_band = 0.25;

// On a large layer, the candidates a structure is compared with in the words' cover: those of
// least lower bound within reach, at most this many. A diverse city built of distorted copies
// of a few hundred shapes has ever more of them within reach as it grows (168 a structure on
// average at 10 000 plots; 216 at 100 000 under this limit), and each is a comparison and
// 16 bytes of the cover. 128 took a quarter less time at 100 000 plots (distort 0.15, eps
// 1 m: 69 s against 93.5 s) for 1.8 % more words (5 002 against 4 914), and at 10 000 plots
// and 2 m 570 words against 558, 4.8 % above the exact minimum's bound instead of 2.6 %.
constexpr std::size_t crowd_limit = 256;

// On a large layer, the shapes measure the pairs in the band past eps only for a structure with
// fewer cover entries than this: 325 000 measurements of the band on the diverse 10 000-plot
// city (distort 0.15, eps 1 m) gave 861 pairs, and one choice more for a structure that has
// many changes little. With 16 the diverse 10 000-plot cities (distort 0.05 and 0.15, eps 0.5,
// 1 and 2 m) took between 2 words fewer and 2 more than with every pair measured, in half the
// scan's time.
constexpr std::size_t band_hungry = 16;

// A structure's cover entries, nearest first, ties to the lower candidate: the order its word is
// chosen and measured in.
bool nearer_first(const cover_entry& x, const cover_entry& y) {
  return x.distance < y.distance || (x.distance == y.distance && x.candidate < y.candidate);
}

// The class tree cut at `within`: every structure under its highest node formed within it.
struct family_cut {
  std::vector<std::uint32_t> representatives;        // per family, its node's representative
  std::vector<std::vector<std::uint32_t>> members;   // per family, ascending
};

family_cut cut_families(const std::vector<dictionary::tree_node>& tree, std::size_t structures, double within) {
  const std::vector<double> level = tree_levels(tree);
  // Parents come after their children, so walking the tree backwards reaches a parent first.
  std::vector<std::uint32_t> top(tree.size(), none);
  for (std::size_t i = tree.size(); i-- > 0;) {
    if (!(level[i] <= within)) continue;
    const std::int64_t parent = tree[i].parent;
    const bool parent_within = parent > 0 && top[static_cast<std::size_t>(parent) - 1] != none;
    top[i] = parent_within ? top[static_cast<std::size_t>(parent) - 1] : static_cast<std::uint32_t>(i);
  }
  family_cut out;
  std::vector<std::uint32_t> index(tree.size(), none);
  for (std::uint32_t s = 0; s < structures; ++s) {
    const std::uint32_t node = top[s];  // a leaf is within any level: it formed at 0
    if (index[node] == none) {
      index[node] = static_cast<std::uint32_t>(out.members.size());
      out.representatives.push_back(static_cast<std::uint32_t>(tree[node].representative));
      out.members.emplace_back();
    }
    out.members[index[node]].push_back(s);
  }
  return out;
}

class queue_run {
public:
  queue_run(const std::vector<similarity::prepared>& all, const std::vector<site>& sites, const options& o, const progress& p)
      : m_all(all), m_sites(sites), m_o(o), m_p(p), m_measured(all.size()), m_aligned(all.size()) {}

  discovery run(const std::vector<adjacency_edge>& adjacency) {
    const std::size_t n = m_all.size();
    discovery out;
    if (n == 0) return out;
    if (!(m_o.eps > 0)) throw std::invalid_argument("eps must be greater than 0");
    stage_clock clock;
    auto lap = [&](double& into) { into = clock.lap(); };
    initialise(out);
    offer_merges(out);
    lap(out.stats.neighbours_s);
    m_p.report(searched_neighbours, "queue");
    offer_joins(adjacency);
    drain(out);
    // The queue's pair caches are done with; what comes next reuses their memory.
    std::vector<std::vector<measured_entry>>().swap(m_measured);
    std::vector<std::vector<aligned_entry>>().swap(m_aligned);
    lap(out.stats.queue_s);
    out.stats.words_after_queue = live_classes();
    m_p.report(queue_drained, "retiring words");
    finish(out);
    lap(out.stats.search_s);
    out.stats.compares = m_compares;
    m_p.report(1.0, "dictionary");
    return out;
  }

  // The cut: the build's steps again, in order, with only the kept merges (o.eps is the cut's).
  discovery replay(const std::vector<adjacency_edge>& adjacency, const std::vector<tree_node>& tree, const std::vector<step_record>& steps) {
    const std::size_t n = m_all.size();
    discovery out;
    if (n == 0) return out;
    if (tree.size() < n) throw std::invalid_argument("the class tree has fewer leaves than there are structures");
    const std::vector<double> levels = tree_levels(tree);
    std::unordered_map<std::int64_t, std::size_t> merge_at_step;
    std::vector<std::array<std::int64_t, 2>> children(tree.size() + 1, {0, 0});
    for (std::size_t i = 0; i < tree.size(); ++i) {
      const tree_node& t = tree[i];
      if (t.node != static_cast<std::int64_t>(i) + 1 || t.representative >= n) throw std::invalid_argument("the class tree's nodes are not 1..N in order");
      if (i >= n) merge_at_step[t.step] = i;
      if (t.parent > 0) {
        if (t.parent <= t.node || t.parent > static_cast<std::int64_t>(tree.size())) throw std::invalid_argument("a class tree node has a parent before it");
        auto& c = children[static_cast<std::size_t>(t.parent)];
        (c[0] == 0 ? c[0] : c[1]) = t.node;
      }
    }
    initialise(out);
    offer_joins(adjacency);
    std::vector<std::uint32_t> slot_of_node(tree.size() + 1, none);
    for (std::uint32_t i = 0; i < n; ++i) slot_of_node[i + 1] = i;
    std::size_t done = 0;
    for (const step_record& s : steps) {
      if (++done % check_every == 0) m_p.report(0.8 * static_cast<double>(done) / static_cast<double>(steps.size()), "cutting the class tree");
      if (s.kind == step_kind::join) {
        if (!replay_next_join(out)) throw std::invalid_argument("the joins of the build's steps do not come out of these structures");
        continue;
      }
      if (s.kind != step_kind::merge) continue;
      const auto found = merge_at_step.find(s.step);
      if (found == merge_at_step.end()) throw std::invalid_argument("merge step " + std::to_string(s.step) + " has no class tree node");
      const tree_node& t = tree[found->second];
      if (!(levels[found->second] <= m_o.eps)) continue;
      const auto& c = children[static_cast<std::size_t>(t.node)];
      if (c[0] == 0 || c[1] == 0) throw std::invalid_argument("class tree node " + std::to_string(t.node) + " does not have two children");
      std::uint32_t a = find_class(slot_of_node[static_cast<std::size_t>(c[0])]), b = find_class(slot_of_node[static_cast<std::size_t>(c[1])]);
      if (a > b) std::swap(a, b);
      choice merged;
      merged.rep = static_cast<std::uint32_t>(t.representative);
      merged.max_error = t.formed_at_error;
      // Not measured: a stand-in within the recorded bound; finish() measures each member once.
      merged.errors_a.assign(m_classes[a].members.size(), t.formed_at_error);
      merged.errors_b.assign(m_classes[b].members.size(), t.formed_at_error);
      execute_merge(out, a, b, std::move(merged), s.key);
      slot_of_node[static_cast<std::size_t>(t.node)] = a;
    }
    if (replay_next_join(out)) throw std::invalid_argument("these structures make more joins than the build's steps hold");
    out.stats.words_after_queue = live_classes();
    m_p.report(0.8, "instances");
    finish(out);
    out.stats.compares = m_compares;
    m_p.report(1.0, "dictionary");
    return out;
  }

private:
  // The next join the queue holds (it holds no merges in a replay); false when none is left.
  bool replay_next_join(discovery& out) {
    while (!m_queue.empty()) {
      const operation op = m_queue.top();
      m_queue.pop();
      if (stale(op)) continue;
      execute_join(out, op.a, op.b, op.key);
      return true;
    }
    return false;
  }

  // ---- distances
  comparison measure(std::size_t a, std::size_t b) {
    if (++m_compares % check_every == 0) m_p.check();
    return similarity::compare(m_all[a], m_all[b], m_o.compare);
  }

  // The member's error under the word, or nothing if it is not within eps (or not admissible).
  std::optional<double> error_under(std::size_t word, std::size_t member) {
    if (word == member) return 0.0;
    const measured m = pair(word, member);
    if (!m.within) return std::nullopt;
    return m.error;
  }

  // The rotation search and the sampled error of a (word, member) pair, measured once: the
  // queue asks for the same representatives again each time one of two neighbours merges.
  struct measured {
    double distance = 0;  // compare(word, member).distance
    double error = 0;     // the sampled error held to eps
    bool within = false;  // error within eps and admissible
  };
  // The pair caches' entries (m_measured, m_aligned below). Flat, so the id sits in what would
  // be padding: 24 and 40 bytes an entry.
  struct measured_entry {
    double distance, error;  // as in measured
    std::uint32_t word;
    bool within;
  };
  struct aligned_entry {
    double distance, rotation_deg, parcel_term, building_term;  // what sampled_error needs, to the bit
    std::uint32_t lo;
    bool mirrored;
  };
  static_assert(sizeof(measured_entry) == 24 && sizeof(aligned_entry) == 40);

  measured pair(std::size_t word, std::size_t member) {
    if (const measured_entry* e = measured_before(word, member)) return {e->distance, e->error, e->within};
    const measured m = judged(word, member, aligned(word, member));
    m_measured[member].push_back({m.distance, m.error, static_cast<std::uint32_t>(word), m.within});
    return m;
  }
  // The pair's entry in the cache, or null if it was never measured.
  const measured_entry* measured_before(std::size_t word, std::size_t member) const {
    for (const auto& e : m_measured[member])
      if (e.word == word) return &e;
    return nullptr;
  }

  // The pair (lo, hi)'s search in the cache, or null if it was never made (as measured_before).
  const aligned_entry* aligned_before(std::size_t lo, std::size_t hi) const {
    for (const auto& e : m_aligned[hi])
      if (e.lo == lo) return &e;
    return nullptr;
  }

  // The rule a member is held to under a word, given their alignment: its sampled error within
  // eps, and admissible. No state: the parallel scans of finish() share it with the queue.
  measured judged(std::size_t word, std::size_t member, const comparison& c) const {
    measured m;
    m.distance = c.distance;
    if (c.distance <= m_o.eps) {
      m.error = similarity::sampled_error(m_all[word], m_all[member], c, m_o.compare);
      m.within = m.error <= m_o.eps && (!m_o.admissible || m_o.admissible(word, member, c));
    }
    return m;
  }

  // compare(a, b), searched once per unordered pair: compare() always searches the pair from
  // the lower structure id and turns the rotation back for the other order, so doing the same
  // here gives compare(b, a) bit for bit without a second search.
  comparison aligned(std::size_t a, std::size_t b) {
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

  // ---- slots
  std::uint32_t find_class(std::uint32_t s) {
    while (m_class_parent[s] != s) s = m_class_parent[s] = m_class_parent[m_class_parent[s]];
    return s;
  }
  std::uint32_t find_cluster(std::uint32_t s) {
    while (m_cluster_parent[s] != s) s = m_cluster_parent[s] = m_cluster_parent[m_cluster_parent[s]];
    return s;
  }
  std::size_t live_classes() const { return m_live_classes; }

  void initialise(discovery& out) {
    const std::size_t n = m_all.size();
    m_classes.resize(n);
    m_clusters.resize(n);
    m_class_parent.resize(n);
    m_cluster_parent.resize(n);
    m_cluster_of.resize(n);
    m_class_stamp.assign(n, 0);
    m_cluster_stamp.assign(n, 0);
    out.tree.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      m_classes[i].rep = i;
      m_classes[i].members = {i};
      m_classes[i].errors = {0.0};
      m_classes[i].node = i + 1;
      m_class_parent[i] = i;
      m_cluster_parent[i] = i;
      m_cluster_of[i] = i;
      m_clusters[i].members = {i};
      m_clusters[i].sx = m_sites[i].x;
      m_clusters[i].sy = m_sites[i].y;
      m_clusters[i].radius = m_sites[i].reach_m;
      m_clusters[i].words = 1;
      out.tree[i] = {static_cast<std::int64_t>(i) + 1, 0, i, 1, 0.0, 0};
    }
    m_live_classes = n;
    m_live_clusters = n;
    m_word_sites = static_cast<std::int64_t>(n);
    m_site_radius_sum = 0;
    for (std::size_t i = 0; i < n; ++i) m_site_radius_sum += m_clusters[i].radius;
  }

  // The exact k nearest neighbours of every structure; the pairs within eps become merges.
  void offer_merges(discovery& out) {
    similarity::knn_options knn;
    knn.k = m_o.candidates;
    knn.compare = m_o.compare;
    knn.threads = m_o.threads;
    similarity::knn_statistics stats;
    auto found = similarity::nearest_neighbours(m_all, knn, m_p.sub(0.0, searched_neighbours), &stats);
    out.stats.neighbour_compares = stats.compares;
    // One entry per pair within eps, from whichever list holds it (a pair may be in one list
    // only: the relation is not symmetric); both ends hold the same distance, compare being
    // symmetric. Each list is released once read: at city scale the lists (k neighbours of
    // 32 bytes per structure) and the entries made from them were the build's peak together.
    for (std::uint32_t i = 0; i < found.size(); ++i) {
      for (const auto& nb : found[i]) {
        if (!(nb.distance <= m_o.eps)) continue;
        const auto j = static_cast<std::uint32_t>(nb.index);
        m_initial.push_back({(1 - m_o.lambda) * nb.distance / m_o.eps, false, std::min(i, j), std::max(i, j), 0, 0, false});
      }
      std::vector<similarity::neighbour>().swap(found[i]);
    }
    std::vector<std::vector<similarity::neighbour>>().swap(found);
    std::sort(m_initial.begin(), m_initial.end(), [](const operation& x, const operation& y) { return x.a < y.a || (x.a == y.a && x.b < y.b); });
    m_initial.erase(std::unique(m_initial.begin(), m_initial.end(), [](const operation& x, const operation& y) { return x.a == y.a && x.b == y.b; }),
                    m_initial.end());
    m_initial.shrink_to_fit();
    out.stats.candidate_pairs = m_initial.size();
    for (const operation& op : m_initial) {
      m_classes[op.a].neighbours.push_back(op.b);
      m_classes[op.b].neighbours.push_back(op.a);
    }
  }

  void offer_joins(const std::vector<adjacency_edge>& adjacency) {
    for (const auto& e : adjacency) {
      if (e.a >= m_clusters.size() || e.b >= m_clusters.size() || e.a == e.b) continue;
      m_clusters[e.a].neighbours.push_back(e.b);
      m_clusters[e.b].neighbours.push_back(e.a);
      offer_join(e.a, e.b);
    }
  }

  // ---- the site term: 1 / (1 + the words in the structure's cluster other than `skip_a`, `skip_b`)
  double site_term(std::uint32_t structure, std::uint32_t skip_a, std::uint32_t skip_b) {
    const std::uint32_t c = find_cluster(m_cluster_of[structure]);
    std::int64_t words = m_clusters[c].words;
    if (find_cluster(m_cluster_of[skip_a]) == c) --words;
    if (skip_b != skip_a && find_cluster(m_cluster_of[skip_b]) == c) --words;
    return 1.0 / (1.0 + static_cast<double>(std::max<std::int64_t>(words, 0)));
  }

  struct choice {
    std::uint32_t rep = none;
    double key = 0, max_error = 0, sum_error = 0;
    std::vector<double> errors_a, errors_b;  // members of a, of b, to rep
  };

  // The best legal representative of the union of classes a and b, if any.
  std::optional<choice> evaluate_merge(std::uint32_t a, std::uint32_t b) {
    const klass& A = m_classes[a];
    const klass& B = m_classes[b];
    const std::size_t size = A.members.size() + B.members.size();
    std::vector<std::uint32_t> candidates;
    if (size <= static_cast<std::size_t>(std::max(m_o.medoid_limit, 2))) {
      candidates = A.members;
      candidates.insert(candidates.end(), B.members.begin(), B.members.end());
    } else {
      // The larger class's representative first (ties: the lower slot's); the other's only if
      // it fails. Trying both would cost the larger class's size in comparisons for a choice
      // the local search revisits anyway.
      const bool a_first = A.members.size() >= B.members.size();
      candidates = a_first ? std::vector<std::uint32_t>{A.rep, B.rep} : std::vector<std::uint32_t>{B.rep, A.rep};
    }
    const bool first_legal_wins = size > static_cast<std::size_t>(std::max(m_o.medoid_limit, 2));
    if (!first_legal_wins) std::sort(candidates.begin(), candidates.end());
    std::optional<choice> best;
    for (const std::uint32_t r : candidates) {
      if (best && first_legal_wins) break;
      choice c;
      c.rep = r;
      c.key = m_o.lambda > 0 ? m_o.lambda * site_term(r, A.rep, B.rep) : 0.0;
      bool legal = true;
      auto fill = [&](const klass& K, std::vector<double>& errors) {
        errors.resize(K.members.size());
        for (std::size_t i = 0; i < K.members.size() && legal; ++i) {
          if (r == K.rep) {
            errors[i] = K.errors[i];
          } else {
            const auto e = error_under(r, K.members[i]);
            if (!e) { legal = false; break; }
            errors[i] = *e;
          }
          c.max_error = std::max(c.max_error, errors[i]);
          c.sum_error += errors[i];
          // Cannot beat the best found so far: stop measuring this candidate.
          if (best && (1 - m_o.lambda) * c.max_error / m_o.eps + c.key > best->key) { legal = false; break; }
        }
      };
      fill(A, c.errors_a);
      if (legal) fill(B, c.errors_b);
      if (!legal) continue;
      c.key += (1 - m_o.lambda) * c.max_error / m_o.eps;
      if (!best || c.key < best->key || (c.key == best->key && c.sum_error < best->sum_error)) best = std::move(c);
    }
    return best;
  }

  void offer_merge(std::uint32_t a, std::uint32_t b) {
    if (a == b) return;
    if (a > b) std::swap(a, b);
    const klass& A = m_classes[a];
    const klass& B = m_classes[b];
    const std::size_t size = A.members.size() + B.members.size();
    // With the representatives as the only candidates, each must be within eps of the other.
    // The spectral lower bound decides that without a comparison, and keys the entry: the
    // comparisons wait until the entry reaches the top (most never do: one of the two classes
    // merges elsewhere first).
    const measured_entry* cached = measured_before(A.rep, B.rep);
    const double distance = cached != nullptr ? cached->distance
                                              : similarity::spectral_lower_bound(m_all[A.rep], m_all[B.rep], m_o.compare) * (1 - bound_slack);
    if (!(distance <= m_o.eps) && size > static_cast<std::size_t>(std::max(m_o.medoid_limit, 2))) return;
    const double lower = (1 - m_o.lambda) * std::min(distance, m_o.eps) / m_o.eps;
    m_queue.push({lower, false, a, b, m_class_stamp[a], m_class_stamp[b], false});
  }

  double union_radius(const cluster& x, const cluster& y) const {
    const double count = static_cast<double>(x.members.size() + y.members.size());
    const double cx = (x.sx + y.sx) / count, cy = (x.sy + y.sy) / count;
    double radius = 0;
    for (const cluster* k : {&x, &y})
      for (const std::uint32_t m : k->members)
        radius = std::max(radius, std::hypot(m_sites[m].x - cx, m_sites[m].y - cy) + m_sites[m].reach_m);
    return radius;
  }

  void offer_join(std::uint32_t a, std::uint32_t b) {
    a = find_cluster(a);
    b = find_cluster(b);
    if (a == b) return;
    if (a > b) std::swap(a, b);
    const double radius = union_radius(m_clusters[a], m_clusters[b]);
    if (!(radius <= m_o.cluster_radius_max_m)) return;
    m_queue.push({radius / m_o.cluster_radius_max_m, true, a, b, m_cluster_stamp[a], m_cluster_stamp[b], true});
  }

  // ---- word-site bookkeeping
  void site_words_change(std::uint32_t cluster_slot, std::int64_t delta) {
    cluster& k = m_clusters[cluster_slot];
    const bool before = k.words > 0;
    k.words += delta;
    const bool after = k.words > 0;
    if (before && !after) { --m_word_sites; m_site_radius_sum -= k.radius; }
    if (!before && after) { ++m_word_sites; m_site_radius_sum += k.radius; }
  }

  void record(discovery& out, step_kind kind, double cost, double key) {
    step_record s;
    s.step = static_cast<std::int64_t>(out.steps.size()) + 1;
    s.kind = kind;
    s.cost = cost;
    s.key = key;
    s.words = static_cast<std::int64_t>(m_live_classes);
    s.clusters = static_cast<std::int64_t>(m_live_clusters);
    s.word_sites = m_word_sites;
    s.mean_site_radius_m = m_word_sites > 0 ? m_site_radius_sum / static_cast<double>(m_word_sites) : 0.0;
    out.steps.push_back(s);
  }

  void execute_merge(discovery& out, std::uint32_t a, std::uint32_t b, choice&& c, double key) {
    klass& A = m_classes[a];
    klass& B = m_classes[b];
    const bool same_rep = c.rep == A.rep;
    site_words_change(find_cluster(m_cluster_of[A.rep]), -1);
    site_words_change(find_cluster(m_cluster_of[B.rep]), -1);
    site_words_change(find_cluster(m_cluster_of[c.rep]), +1);
    // The union, members ascending, with their errors to the new representative.
    std::vector<std::uint32_t> members;
    std::vector<double> errors;
    members.reserve(A.members.size() + B.members.size());
    errors.reserve(members.capacity());
    std::size_t i = 0, j = 0;
    while (i < A.members.size() || j < B.members.size()) {
      if (j == B.members.size() || (i < A.members.size() && A.members[i] < B.members[j])) {
        members.push_back(A.members[i]);
        errors.push_back(c.errors_a[i++]);
      } else {
        members.push_back(B.members[j]);
        errors.push_back(c.errors_b[j++]);
      }
    }
    const std::int64_t node = static_cast<std::int64_t>(out.tree.size()) + 1;
    out.tree[static_cast<std::size_t>(A.node - 1)].parent = node;
    out.tree[static_cast<std::size_t>(B.node - 1)].parent = node;
    out.tree.push_back({node, 0, c.rep, members.size(), c.max_error, static_cast<std::int64_t>(out.steps.size()) + 1});
    A.members = std::move(members);
    A.errors = std::move(errors);
    A.rep = c.rep;
    A.max_error = c.max_error;
    A.sum_error = c.sum_error;
    A.node = node;
    if (!same_rep) ++m_class_stamp[a];
    // A's entries stay good while its representative does; then only B's neighbours that A did
    // not have are offered (A's own are still queued). While A's next union can still be small
    // enough to try every member as the representative, each is offered again, as it is after
    // any change of it. (With a limit of 2 that is never: a pair keeping its representative
    // re-offered all its neighbours, 460 000 entries at 100 000 structures, each a duplicate.)
    const bool offer_new_only = same_rep && A.members.size() + 1 > static_cast<std::size_t>(std::max(m_o.medoid_limit, 2));
    std::vector<std::uint32_t> gained = std::move(B.neighbours);
    m_class_stamp[b] = dead;
    B.members.clear();
    B.members.shrink_to_fit();
    B.errors.clear();
    B.errors.shrink_to_fit();
    B.neighbours = {};
    m_class_parent[b] = a;
    --m_live_classes;
    ++out.stats.merges;
    record(out, step_kind::merge, c.max_error, key);
    // The merged class's neighbours, resolved and deduplicated: A's and B's, each offered again
    // (or, with the representative kept, only B's that A did not have).
    const auto find = [this](std::uint32_t s) { return find_class(s); };
    resolve_neighbours(A.neighbours, a, find);
    resolve_neighbours(gained, a, find);
    std::vector<std::uint32_t> offered, merged;
    if (offer_new_only) std::set_difference(gained.begin(), gained.end(), A.neighbours.begin(), A.neighbours.end(), std::back_inserter(offered));
    std::set_union(A.neighbours.begin(), A.neighbours.end(), gained.begin(), gained.end(), std::back_inserter(merged));
    A.neighbours = std::move(merged);
    const std::vector<std::uint32_t>& offers = offer_new_only ? offered : A.neighbours;
    prefetch_offers(offers);
    for (const std::uint32_t nb : offers) offer_merge(a, nb);
  }

  // offer_merge() reads, for each neighbour, its class, then its representative's spectra and
  // pair cache: misses that each wait for the one before, a sixth of the queue's time (the
  // bound's few hundred operations are not). Asked for all the neighbours first, stage by
  // stage, the loads of one stage overlap. Only hints: nothing is read that would not be.
  void prefetch_offers(const std::vector<std::uint32_t>& slots) {
    for (const std::uint32_t s : slots) __builtin_prefetch(&m_classes[s]);
    m_prefetch.clear();
    for (const std::uint32_t s : slots) m_prefetch.push_back(m_classes[s].rep);
    for (const std::uint32_t r : m_prefetch) {
      __builtin_prefetch(&m_all[r]);
      __builtin_prefetch(&m_measured[r]);
    }
    for (const std::uint32_t r : m_prefetch) {
      const similarity::prepared& p = m_all[r];
      __builtin_prefetch(p.sig);
      __builtin_prefetch(m_measured[r].data());
      // The first lines of the magnitudes; the hardware prefetcher follows the rest.
      const char* m = reinterpret_cast<const char*>(p.parcel_magnitude.data());
      for (std::size_t line = 0; line < 4; ++line) __builtin_prefetch(m + 64 * line);
    }
  }

  // Neighbour slots as their live classes or clusters (`find`), ascending, once each, without
  // `self`.
  template <class Find>
  static void resolve_neighbours(std::vector<std::uint32_t>& slots, std::uint32_t self, const Find& find) {
    for (auto& nb : slots) nb = find(nb);
    std::sort(slots.begin(), slots.end());
    slots.erase(std::unique(slots.begin(), slots.end()), slots.end());
    slots.erase(std::remove(slots.begin(), slots.end(), self), slots.end());
  }

  void execute_join(discovery& out, std::uint32_t a, std::uint32_t b, double key) {
    cluster& A = m_clusters[a];
    cluster& B = m_clusters[b];
    const double radius = union_radius(A, B);
    const std::int64_t words = A.words + B.words;
    site_words_change(a, -A.words);
    site_words_change(b, -B.words);
    for (const std::uint32_t m : B.members) m_cluster_of[m] = a;
    A.members.insert(A.members.end(), B.members.begin(), B.members.end());
    std::sort(A.members.begin(), A.members.end());
    A.sx += B.sx;
    A.sy += B.sy;
    A.radius = radius;
    site_words_change(a, words);
    ++m_cluster_stamp[a];
    A.neighbours.insert(A.neighbours.end(), B.neighbours.begin(), B.neighbours.end());
    m_cluster_stamp[b] = dead;
    B.members.clear();
    B.members.shrink_to_fit();
    B.neighbours.clear();
    B.neighbours.shrink_to_fit();
    B.words = 0;
    m_cluster_parent[b] = a;
    --m_live_clusters;
    ++out.stats.joins;
    record(out, step_kind::join, radius, key);
    resolve_neighbours(A.neighbours, a, [this](std::uint32_t s) { return find_cluster(s); });
    for (const std::uint32_t nb : A.neighbours) offer_join(a, nb);
  }

  // An entry whose slots have merged or joined since it was made: merges and joins hold
  // slots as they were, and a merged slot has a new stamp and its own entries.
  bool stale(const operation& op) const {
    const std::vector<std::uint32_t>& stamp = op.join ? m_cluster_stamp : m_class_stamp;
    return stamp[op.a] != op.va || stamp[op.b] != op.vb;
  }

  void drain(discovery& out) {
    m_queue.push_all(m_initial);
    m_initial.clear();
    m_initial.shrink_to_fit();
    const double start = static_cast<double>(m_live_classes);
    std::size_t popped = 0;
    // Each merge or join leaves the entries of its two old slots in the queue, to be skipped
    // when they come up; at city scale they are most of it. When the queue has doubled since
    // it was last cleared, they go at once (linear in its size, so no more than a constant per
    // push overall), which keeps it small enough for its top levels to stay in the cache.
    std::size_t clear_at = std::max<std::size_t>(2 * m_queue.size(), std::size_t{1} << 20);
    while (!m_queue.empty()) {
      if (m_queue.size() > clear_at) {
        m_queue.remove_if([&](const operation& x) { return stale(x); });
        clear_at = std::max<std::size_t>(2 * m_queue.size(), std::size_t{1} << 20);
      }
      operation op = m_queue.top();
      m_queue.pop();
      if (++popped % check_every == 0) {
        m_p.check();
        m_p.report(searched_neighbours + (queue_drained - searched_neighbours) * (1.0 - static_cast<double>(m_live_classes) / start), "queue");
      }
      if (stale(op)) continue;
      if (op.join) {
        execute_join(out, op.a, op.b, op.key);
        continue;
      }
      // A large union's cost is at least its representatives' error one under the other: that
      // one comparison first, and the entry goes back if it no longer leads, before the
      // union's comparisons are made.
      const klass& A = m_classes[op.a];
      const klass& B = m_classes[op.b];
      if (!op.evaluated && A.members.size() + B.members.size() > static_cast<std::size_t>(std::max(m_o.medoid_limit, 2))) {
        // The union's representative is one of the two: its cost is at least the other
        // representative's error under it. The one evaluate_merge() tries first (the larger
        // class's) is measured first, and the other only if the first's bound does not lead.
        const bool a_first = A.members.size() >= B.members.size();
        const std::uint32_t first = a_first ? A.rep : B.rep, second = a_first ? B.rep : A.rep;
        const auto leads = [&](double bound) {
          return !(bound > op.key && !m_queue.empty() && later()(operation{bound, false, op.a, op.b, 0, 0, false}, m_queue.top()));
        };
        const measured one = pair(first, second);
        // With a single structure on the smaller side, the first candidate is legal exactly
        // when that structure is within eps of it, and the union's cost is then known.
        const bool smaller_single = std::min(A.members.size(), B.members.size()) == 1;
        const double larger_max = a_first ? A.max_error : B.max_error;
        double bound = (1 - m_o.lambda) * (one.within ? (smaller_single ? std::max(larger_max, one.error) : one.error) : m_o.eps) / m_o.eps;
        bool within = one.within;
        if (!within || (!smaller_single && !leads(bound))) {
          const measured other = pair(second, first);
          if (other.within) bound = std::min(bound, (1 - m_o.lambda) * other.error / m_o.eps);
          within = within || other.within;
        }
        if (!within) continue;
        if (!leads(bound)) {
          op.key = bound;
          m_queue.push(op);
          continue;
        }
      }
      auto c = evaluate_merge(op.a, op.b);
      if (!c) continue;
      // Measured when the classes were smaller (an entry outlives growth that keeps the
      // representatives): what it holds is no longer the merge's key, so it is looked at again.
      if (op.evaluated && c->key != op.key) op.evaluated = false;
      // Lazy: the entry held a lower bound; taken only if its true key still leads the queue.
      if (!op.evaluated && !m_queue.empty() && later()(operation{c->key, false, op.a, op.b, 0, 0, false}, m_queue.top())) {
        op.key = c->key;
        op.evaluated = true;
        m_queue.push(op);
        continue;
      }
      execute_merge(out, op.a, op.b, std::move(*c), c->key);
    }
  }

  // ---- the local search and the final assignment (cover_entry: cover.hpp; its candidate an
  // index into the candidate list)

  void finish(discovery& out) {
    const std::size_t n = m_all.size();
    stage_clock clock;
    // The queue's words, numbered by representative.
    std::vector<std::uint32_t> queue_rep;
    std::vector<std::int64_t> node_of(n, 0);  // class node of a queue representative
    std::vector<std::uint32_t> own(n);        // each structure's queue representative
    std::vector<double> own_error(n);
    for (std::uint32_t s = 0; s < n; ++s)
      if (m_class_stamp[s] != dead) {
        queue_rep.push_back(m_classes[s].rep);
        node_of[m_classes[s].rep] = m_classes[s].node;
        for (std::size_t i = 0; i < m_classes[s].members.size(); ++i) {
          own[m_classes[s].members[i]] = m_classes[s].rep;
          own_error[m_classes[s].members[i]] = m_classes[s].errors[i];
        }
      }
    std::sort(queue_rep.begin(), queue_rep.end());
    // Candidate words: every structure on a layer small enough to measure its whole eps-graph,
    // else the queue's words and the families' representatives (below).
    const bool full = m_o.retire && n <= static_cast<std::size_t>(std::max(m_o.full_graph_limit, 0));
    // Families: the class tree cut at a tenth of eps, each family every structure within that
    // of one representative: copies of one shape, near enough. A city repeats its shapes, and a
    // cover of structures can pay a second copy of a word for the copies of a neighbour's shape
    // the first just misses (on the 10 000 tiled city, 72 of 294 words were second copies of
    // shapes already in the dictionary). Families covered whole are the cleaner problem, and
    // their representatives are candidates too: 232 words there without them, 226 with.
    const family_cut families = cut_families(out.tree, n, family_share * m_o.eps);
    const bool with_families = m_o.retire && !full;
    std::vector<std::uint32_t> candidate_rep = full ? std::vector<std::uint32_t>(n) : queue_rep;
    if (full) std::iota(candidate_rep.begin(), candidate_rep.end(), 0u);
    if (with_families) {
      candidate_rep.insert(candidate_rep.end(), families.representatives.begin(), families.representatives.end());
      std::sort(candidate_rep.begin(), candidate_rep.end());
      candidate_rep.erase(std::unique(candidate_rep.begin(), candidate_rep.end()), candidate_rep.end());
    }
    std::vector<std::uint32_t> candidate_of(n, none);
    for (std::uint32_t c = 0; c < candidate_rep.size(); ++c) candidate_of[candidate_rep[c]] = c;
    const std::size_t candidates = candidate_rep.size();

    // Every candidate within eps of every structure: the candidates whose lower bound is within
    // eps and the shape band beyond it (the shapes can accept what the spectra put a little past
    // eps), from a k-d tree of the candidates' spectra (similarity::candidate_index), then
    // compare() decides, and the shapes in the band.
    std::vector<std::vector<cover_entry>> cover(n);
    if (m_o.retire && candidates > 1) {
      const similarity::candidate_index index(m_all, candidate_rep, m_o.compare);
      std::atomic<std::size_t> compares{0};
      const double band = m_o.held_alignment ? shape_band * m_o.eps : 0.0;
      const double reach = (m_o.eps + band) * (1 + bound_slack);
      parallel_for(n, m_o.threads, m_p.sub(queue_drained, candidates_scanned), [&](std::size_t s) {
        thread_local std::vector<std::uint32_t> near;
        thread_local std::vector<std::pair<comparison, std::uint32_t>> in_band;  // (its compare(), candidate)
        std::vector<cover_entry> mine;
        std::size_t local = 0;
        auto consider = [&](std::uint32_t c) {
          const std::uint32_t r = candidate_rep[c];
          if (r == own[s]) { mine.push_back({own_error[s], c}); return; }
          ++local;
          const comparison found = similarity::compare(m_all[r], m_all[s], m_o.compare);
          const measured m = judged(r, s, found);
          if (m.within) {
            mine.push_back({m.error, c});
          } else if (band > 0 && found.distance <= m_o.eps + band && !(m.distance <= m_o.eps && m.error <= m_o.eps)) {
            in_band.emplace_back(found, c);
          }
        };
        in_band.clear();
        if (candidate_of[s] != none) mine.push_back({0.0, candidate_of[s]});
        index.nearest_within(s, reach, full ? std::numeric_limits<std::size_t>::max() : crowd_limit, near);
        for (const std::uint32_t r : near) consider(candidate_of[r]);
        // Just past eps the spectra cannot tell: the shapes decide (at the spectra's angle or the
        // vertices'; and on a small layer also turned, which rescues a pair within 2 % of eps for
        // 80 measurements: the Bubenec plots and buildings at 1 m reach their exact minimum with
        // the turns and take a word more without; on the 10 000 and 100 000 tiled cities they
        // gave one word fewer for a long search). On a large layer only for a structure that
        // has few words to choose from: one more choice matters where there are few.
        if (full || mine.size() < band_hungry)
          for (const auto& [found, c] : in_band) {
            const std::uint32_t r = candidate_rep[c];
            const comparison held = m_o.held_alignment(r, s, found, full);
            if (held.distance <= m_o.eps && (!m_o.admissible || m_o.admissible(r, s, held))) mine.push_back({held.distance, c, true});
          }
        cover[s] = std::move(mine);
        compares += local;
      }, 32, "searching words");
      m_compares += compares;
    }
    out.stats.scan_s = clock.lap();
    m_p.report(candidates_scanned, "covering");
    // The queue's own answer is always there, even where the scan's bounds would have cut it.
    for (std::uint32_t s = 0; s < n; ++s) {
      const std::uint32_t c = candidate_of[own[s]];
      if (std::none_of(cover[s].begin(), cover[s].end(), [&](const cover_entry& e) { return e.candidate == c; })) cover[s].push_back({own_error[s], c});
      std::sort(cover[s].begin(), cover[s].end(), nearer_first);
    }

    // The alignment of s under the word represented by r, with the error it is held to: the
    // spectra's sampled error, and its shapes' when they are checked.
    auto instance_under = [&](std::size_t r, std::size_t s, bool turns = true) {
      if (r == s) return comparison{};
      comparison c = similarity::compare(m_all[r], m_all[s], m_o.compare);
      if (m_o.held_alignment) return m_o.held_alignment(r, s, c, turns);
      c.distance = similarity::sampled_error(m_all[r], m_all[s], c, m_o.compare);
      return c;
    };

    // The words: the queue's classes, improved by local search; and greedy set cover, improved
    // the same way. The fewer words win (the queue's on a tie).
    std::vector<std::uint32_t> queue_words;
    for (const std::uint32_t r : queue_rep) queue_words.push_back(candidate_of[r]);
    std::vector<std::uint32_t> chosen = queue_words;
    const std::size_t per_word = full ? 200 : 20;
    auto problem_of_cover = [&] {
      cover_problem problem;
      problem.elements = n;
      problem.covers.resize(candidates);
      for (std::uint32_t s = 0; s < n; ++s)
        for (const auto& e : cover[s]) problem.covers[e.candidate].push_back(s);
      return problem;
    };
    if (m_o.retire) {
      const cover_problem problem = problem_of_cover();
      auto from_queue = improve_cover(problem, queue_words);
      auto from_greedy = improve_cover(problem, greedy_cover(problem));
      chosen = from_greedy.size() < from_queue.size() ? std::move(from_greedy) : std::move(from_queue);
      if (full || with_families) {
        auto from_families = improve_cover(problem, cover_families(problem, families, cover, candidates));
        if (from_families.size() < chosen.size()) chosen = std::move(from_families);
      }
      // Then iterated local search; its length grows with the layer, bounded so a large
      // layer's run stays dominated by its measuring, not by this.
      // (On the whole eps-graph of a small layer a long search pays; on the queue's words of a
      // large one, whose words cover hundreds of structures each, it found no word more.)
      const int iterations = static_cast<int>(std::min<std::size_t>(200000, per_word * chosen.size() + 2000));
      chosen = improve_cover(problem, iterated_cover(problem, std::move(chosen), iterations));
      chosen = steered(problem, std::move(chosen), candidate_rep, iterations);
      // Among covers of as many words, one whose words lie nearer their structures: each
      // structure weighed by its mean radius, since a structure's IoU falls with its error over
      // its size, and the area-weighted IoU counts it by its area.
      if (!(m_o.lambda > 0)) {
        std::vector<double> weight(n);
        for (std::uint32_t s = 0; s < n; ++s) weight[s] = m_all[s].sig->mean_radius;
        chosen = recentre_cover(problem, cover, weight, std::move(chosen));
      }
      if (!is_cover(problem, chosen)) throw std::logic_error("the local search lost a structure's word");
    }

    out.stats.cover_s = clock.lap();
    // Every structure under its nearest chosen word whose shapes hold it. The cover's pairs
    // are the spectra's estimate; the nearest chosen word of each structure is measured on the
    // shapes now, and a pair that fails leaves the cover problem, whose cover is then mended
    // (completed, then improved) around it, until every structure's nearest word holds it or
    // the rounds run out (then settle_shape_failures moves it, or makes it a word).
    std::vector<comparison> held(n);
    std::vector<std::uint32_t> held_by(n, none);  // the candidate whose alignment `held` is
    std::vector<bool> alive(candidates, false);
    constexpr int mending_rounds = 8;
    // Pairs of a structure measured on the shapes when one of its pairs fails: on the diverse
    // 10 000-plot city (distort 0.05, eps 1 m) 32 gave the words that all of them give (522),
    // 8 one more; at 100 000 plots, all of them were 7.7 M measurements.
    constexpr std::size_t mending_budget = 32;
    for (int round = 0;; ++round) {
      std::fill(alive.begin(), alive.end(), false);
      for (const std::uint32_t c : chosen) alive[c] = true;
      std::atomic<std::size_t> failures{0}, checks{0};
      parallel_for(n, m_o.threads, m_p, [&](std::size_t s) {
        auto& entries = cover[s];
        for (std::size_t i = 0; i < entries.size(); ++i) {
          const std::uint32_t c = entries[i].candidate;
          if (!alive[c]) continue;
          if (held_by[s] == c) return;
          const comparison a = instance_under(candidate_rep[c], s);
          ++checks;
          if (a.distance <= m_o.eps && (!m_o.admissible || m_o.admissible(candidate_rep[c], s, a))) {
            held[s] = a;
            held_by[s] = c;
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
            if (!e.held && candidate_rep[e.candidate] != s && measured_here++ < mending_budget) {
              const comparison h = instance_under(candidate_rep[e.candidate], s, false);
              ++checks;
              if (!(h.distance <= m_o.eps) || (m_o.admissible && !m_o.admissible(candidate_rep[e.candidate], s, h))) {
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
      });
      m_compares += checks;
      out.stats.shape_mended += failures;
      if (failures == 0 || !m_o.retire || round + 1 == mending_rounds) break;
      const cover_problem problem = problem_of_cover();
      chosen = complete_cover(problem, std::move(chosen));
      chosen = improve_cover(problem, std::move(chosen));
    }
    out.stats.mend_s = clock.lap();
    out.stats.retired = queue_words.size() > chosen.size() ? queue_words.size() - chosen.size() : 0;
    auto best_other = [&](std::uint32_t s, std::uint32_t skip) -> const cover_entry* {
      for (const auto& e : cover[s])
        if (e.candidate != skip && alive[e.candidate]) return &e;
      return nullptr;
    };
    // The words the local search dropped, as one step of the curves; and the sites they leave.
    for (const std::uint32_t r : queue_rep)
      if (!alive[candidate_of[r]]) site_words_change(find_cluster(m_cluster_of[r]), -1);
    for (const std::uint32_t c : chosen)
      if (node_of[candidate_rep[c]] == 0) site_words_change(find_cluster(m_cluster_of[candidate_rep[c]]), +1);
    m_live_classes = chosen.size();
    if (m_o.retire) record(out, step_kind::retire, 0.0, 0.0);

    // Final: every structure under the word that holds it; one the mending did not settle
    // (no chosen word within eps on its shapes) goes to settle_shape_failures.
    std::vector<std::uint32_t> final_index(candidates, none);
    for (std::uint32_t c = 0; c < candidates; ++c)
      if (alive[c]) {
        final_index[c] = static_cast<std::uint32_t>(out.words.size());
        word wd;
        wd.representative = candidate_rep[c];
        wd.node = node_of[candidate_rep[c]] != 0 ? node_of[candidate_rep[c]] : static_cast<std::int64_t>(candidate_rep[c]) + 1;
        out.words.push_back(std::move(wd));
      }
    out.instances.resize(n);
    std::vector<char> failed(n, 0);
    for (std::uint32_t s = 0; s < n; ++s) {
      std::uint32_t c = held_by[s];
      if (c == none || !alive[c]) {
        const cover_entry* e = best_other(s, none);
        // Its pairs all refused by the shapes: it keeps one of the chosen words for now.
        c = e != nullptr ? e->candidate : chosen.front();
        failed[s] = 1;
      }
      out.instances[s].word = final_index[c];
      out.instances[s].alignment = held[s];
      out.words[final_index[c]].members.push_back(s);
    }
    settle_shape_failures(out, cover, alive, final_index, failed, instance_under);
    for (auto& w : out.words) {
      double sum = 0;
      for (const std::size_t m : w.members) {
        const double e = out.instances[m].alignment.distance;
        w.max_error = std::max(w.max_error, e);
        sum += e;
      }
      w.mean_error = w.members.empty() ? 0.0 : sum / static_cast<double>(w.members.size());
    }

    // Clusters: numbered 1.. by their lowest structure; the sites are those holding words.
    std::vector<std::int64_t> cluster_id(n, 0);
    std::int64_t next_id = 0;
    out.cluster_of.resize(n);
    for (std::uint32_t s = 0; s < n; ++s) {
      const std::uint32_t c = find_cluster(m_cluster_of[s]);
      if (cluster_id[c] == 0) cluster_id[c] = ++next_id;
      out.cluster_of[s] = cluster_id[c];
    }
    std::vector<std::int64_t> site_index(static_cast<std::size_t>(next_id) + 1, -1);
    for (std::size_t w = 0; w < out.words.size(); ++w) {
      const std::size_t r = out.words[w].representative;
      const std::int64_t id = out.cluster_of[r];
      out.words[w].cluster = id;
      if (site_index[static_cast<std::size_t>(id)] < 0) {
        site_index[static_cast<std::size_t>(id)] = static_cast<std::int64_t>(out.sites.size());
        const cluster& k = m_clusters[find_cluster(m_cluster_of[r])];
        cluster_site site;
        site.id = id;
        site.structures.assign(k.members.begin(), k.members.end());
        site.radius_m = k.radius;
        site.x = k.sx / static_cast<double>(k.members.size());
        site.y = k.sy / static_cast<double>(k.members.size());
        out.sites.push_back(std::move(site));
      }
      auto& site = out.sites[static_cast<std::size_t>(site_index[static_cast<std::size_t>(id)])];
      site.words.push_back(w);
      site.served += out.words[w].members.size();
    }
    std::sort(out.sites.begin(), out.sites.end(), [](const cluster_site& x, const cluster_site& y) { return x.id < y.id; });
  }

  // With lambda > 0, words traded against sites: a site costs lambda / (1 - lambda) words
  // (capped at 4), so at lambda 0.5 a word more is worth a site less; then words move into
  // sites that hold more words. With lambda 0, `chosen` as it is.
  std::vector<std::uint32_t> steered(const cover_problem& problem, std::vector<std::uint32_t> chosen, const std::vector<std::uint32_t>& candidate_rep,
                                     int iterations) {
    if (!(m_o.lambda > 0)) return chosen;
    const std::size_t candidates = candidate_rep.size();
    std::vector<std::uint32_t> site(candidates);
    for (std::uint32_t c = 0; c < candidates; ++c) site[c] = find_cluster(m_cluster_of[candidate_rep[c]]);
    const double site_cost = std::min(4.0, m_o.lambda / std::max(1e-9, 1 - m_o.lambda));
    chosen = iterated_cover(problem, std::move(chosen), iterations, &site, m_all.size(), site_cost);
    return reseat_cover(problem, std::move(chosen), site, m_all.size());
  }

  // The families' own set cover: family g is covered by candidate c when every member of g has
  // c within eps; solved as the structures' is (greedy, local search), on a problem a hundred
  // times smaller, then completed on the structures for any family no one candidate covers whole.
  std::vector<std::uint32_t> cover_families(const cover_problem& structures, const family_cut& families,
                                            const std::vector<std::vector<cover_entry>>& cover, std::size_t candidates) const {
    cover_problem problem;
    problem.elements = families.members.size();
    problem.covers.resize(candidates);
    std::vector<std::uint32_t> hits(candidates, 0), touched;
    for (std::uint32_t g = 0; g < families.members.size(); ++g) {
      touched.clear();
      for (const std::uint32_t s : families.members[g])
        for (const cover_entry& e : cover[s])
          if (hits[e.candidate]++ == 0) touched.push_back(e.candidate);
      for (const std::uint32_t c : touched) {
        if (hits[c] == families.members[g].size()) problem.covers[c].push_back(g);
        hits[c] = 0;
      }
    }
    std::vector<std::uint32_t> chosen = improve_cover(problem, greedy_cover(problem));
    // As many iterations as a small layer gets while the families are as few; on a diverse
    // city, where nearly every structure is a family of its own, as many as a large one.
    const std::size_t per_word = families.members.size() <= static_cast<std::size_t>(std::max(m_o.full_graph_limit, 0)) ? 200 : 20;
    const int iterations = static_cast<int>(std::min<std::size_t>(200000, per_word * chosen.size() + 2000));
    chosen = improve_cover(problem, iterated_cover(problem, std::move(chosen), iterations));
    return complete_cover(structures, std::move(chosen));
  }

  // The structures whose word failed the shape check, in index order: each moves to the
  // nearest other word within eps (the local search's candidates, in the order of their sampled
  // error, at their own angles, then turned; then the words this made) whose shapes pass too,
  // or becomes a word itself.
  template <class InstanceUnder>
  void settle_shape_failures(discovery& out, const std::vector<std::vector<cover_entry>>& cover, const std::vector<bool>& alive,
                             const std::vector<std::uint32_t>& final_index, const std::vector<char>& failed, const InstanceUnder& instance_under) {
    const std::size_t n = m_all.size();
    std::vector<std::size_t> made;  // indices into out.words of the words made here
    for (std::size_t s = 0; s < n; ++s) {
      if (!failed[s]) continue;
      m_p.check();
      std::optional<std::size_t> moved_to;
      comparison alignment;
      auto try_word = [&](std::size_t w, bool turns) {
        const std::size_t r = out.words[w].representative;
        if (w == out.instances[s].word) return false;
        const comparison c = instance_under(r, s, turns);
        ++m_compares;
        if (!(c.distance <= m_o.eps) || (m_o.admissible && !m_o.admissible(r, s, c))) return false;
        moved_to = w;
        alignment = c;
        return true;
      };
      // The other words at their spectra's angles first (the turns cost 80 measurements a word).
      for (const bool turns : {false, true})
        for (const auto& e : cover[s])
          if (!moved_to && alive[e.candidate] && try_word(final_index[e.candidate], turns)) break;
      // Then any word of the dictionary (a cut's cover holds only the structure's own class),
      // nearest by the spectral lower bound first, as far as the shapes can accept a pair; the
      // words made here are among them.
      if (!moved_to) {
        std::vector<std::pair<double, std::size_t>> near;
        for (std::size_t w = 0; w < out.words.size(); ++w) {
          const double bound = similarity::spectral_lower_bound(m_all[out.words[w].representative], m_all[s], m_o.compare) * (1 - bound_slack);
          if (bound <= m_o.eps * (1 + shape_band)) near.emplace_back(bound, w);
        }
        std::sort(near.begin(), near.end());
        for (const auto& [bound, w] : near)
          if (try_word(w, true)) break;
      }
      auto& old_members = out.words[out.instances[s].word].members;
      old_members.erase(std::find(old_members.begin(), old_members.end(), s));
      if (moved_to) {
        ++out.stats.shape_moved;
        out.instances[s].word = *moved_to;
        out.instances[s].alignment = alignment;
        auto& members = out.words[*moved_to].members;
        members.insert(std::upper_bound(members.begin(), members.end(), s), s);
        continue;
      }
      ++out.stats.shape_words;
      word wd;
      wd.representative = s;
      wd.node = static_cast<std::int64_t>(s) + 1;  // its leaf in the class tree
      wd.members = {s};
      out.instances[s].word = out.words.size();
      out.instances[s].alignment = comparison{};
      made.push_back(out.words.size());
      out.words.push_back(std::move(wd));
      site_words_change(find_cluster(m_cluster_of[s]), +1);
    }
    if (made.empty()) return;
    m_live_classes += made.size();
    // The words stay ordered by representative (what the layers number them by).
    std::vector<std::size_t> order(out.words.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return out.words[x].representative < out.words[y].representative; });
    std::vector<std::size_t> renumber(order.size());
    std::vector<word> sorted;
    sorted.reserve(order.size());
    for (std::size_t i = 0; i < order.size(); ++i) {
      renumber[order[i]] = i;
      sorted.push_back(std::move(out.words[order[i]]));
    }
    out.words = std::move(sorted);
    for (auto& inst : out.instances) inst.word = renumber[inst.word];
    if (!out.steps.empty() && out.steps.back().kind == step_kind::retire) {
      step_record& last = out.steps.back();
      last.words = static_cast<std::int64_t>(m_live_classes);
      last.word_sites = m_word_sites;
      last.mean_site_radius_m = m_word_sites > 0 ? m_site_radius_sum / static_cast<double>(m_word_sites) : 0.0;
    }
  }

  const std::vector<similarity::prepared>& m_all;
  const std::vector<site>& m_sites;
  const options& m_o;
  const progress& m_p;
  std::vector<klass> m_classes;
  std::vector<cluster> m_clusters;
  std::vector<std::uint32_t> m_class_parent, m_cluster_parent, m_cluster_of;
  // Per slot, its version while it is alive, `dead` once merged or joined into another. A
  // class's changes with its representative: a merge entry rests on its two representatives
  // (its key is their bound), so it stays good while they stay, however the classes grow; a
  // cluster's changes with every join. Entries hold both stamps as they were; most of the
  // queue's pops are entries gone stale, and this is all that is read to drop them (4 bytes a
  // slot, where the classes and clusters they stood for are a hundred bytes each, rarely cached).
  std::vector<std::uint32_t> m_class_stamp, m_cluster_stamp;
  four_ary_heap<operation, later> m_queue;
  std::vector<operation> m_initial;
  std::size_t m_live_classes = 0, m_live_clusters = 0;
  std::int64_t m_word_sites = 0;
  double m_site_radius_sum = 0;
  std::size_t m_compares = 0;
  // The pair caches, one short list per structure: m_measured[member] holds the words it was
  // measured under, m_aligned[hi] the pairs (lo, hi) searched, lo the lower structure id. A
  // structure meets a few representatives only, so its list, scanned in order, is a cache line
  // or two; a hash table keyed by the pair was a miss or two per lookup and a fifth of the
  // queue's time (std::unordered_map), or, open-addressed (tsl::robin_map), 1.8 GB more at the
  // 1 000 000-structure peak, its doubling table half empty.
  std::vector<std::vector<measured_entry>> m_measured;
  std::vector<std::vector<aligned_entry>> m_aligned;
  std::vector<std::uint32_t> m_prefetch;  // prefetch_offers()'s representatives
};

}  // namespace

discovery discover(const std::vector<similarity::prepared>& all, const std::vector<site>& sites,
                   const std::vector<adjacency_edge>& adjacency, const options& o, const progress& p) {
  if (sites.size() != all.size()) throw std::invalid_argument("one site per structure is needed");
  if (!(o.lambda >= 0 && o.lambda <= 1)) throw std::invalid_argument("lambda must be within [0, 1]");
  if (!(o.cluster_radius_max_m > 0)) throw std::invalid_argument("cluster_radius_max_m must be greater than 0");
  queue_run run(all, sites, o, p);
  return run.run(adjacency);
}

std::vector<double> tree_levels(const std::vector<tree_node>& tree) {
  std::vector<double> level(tree.size());
  for (std::size_t i = 0; i < tree.size(); ++i) level[i] = tree[i].formed_at_error;
  // Children come before their parents, so each node has its whole subtree when it is reached.
  for (std::size_t i = 0; i < tree.size(); ++i)
    if (tree[i].parent > 0 && static_cast<std::size_t>(tree[i].parent) <= tree.size()) {
      double& up = level[static_cast<std::size_t>(tree[i].parent) - 1];
      up = std::max(up, level[i]);
    }
  return level;
}

std::optional<double> level_for_words(const std::vector<tree_node>& tree, const std::vector<double>& levels, std::size_t structures,
                                      std::size_t words) {
  // Each merge node kept is one class less, and the kept nodes at a level are those at or
  // below it, so the classes at level v are N - #{merge nodes of level <= v}.
  std::vector<double> merges(levels.begin() + static_cast<std::ptrdiff_t>(std::min(structures, tree.size())), levels.end());
  if (words >= structures) return 0.0;
  const std::size_t needed = structures - words;
  if (needed > merges.size()) return std::nullopt;
  std::nth_element(merges.begin(), merges.begin() + static_cast<std::ptrdiff_t>(needed - 1), merges.end());
  return merges[needed - 1];
}

discovery cut(const std::vector<similarity::prepared>& all, const std::vector<site>& sites, const std::vector<adjacency_edge>& adjacency,
              const std::vector<tree_node>& tree, const std::vector<step_record>& steps, const options& o, const progress& p) {
  if (sites.size() != all.size()) throw std::invalid_argument("one site per structure is needed");
  if (!(o.eps >= 0)) throw std::invalid_argument("eps must be at least 0");
  options replay = o;
  replay.retire = false;
  queue_run run(all, sites, replay, p);
  return run.replay(adjacency, tree, steps);
}

}  // namespace urbandict::dictionary
