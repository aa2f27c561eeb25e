#pragma once
// The queue of discover.hpp: classes merge and clusters join, bottom-up, from one priority queue
// of operations (queue.cpp), the pairs it measures cached once each (pair_cache.cpp). Then the
// words' cover over the eps-graph (word_cover.hpp) chooses the words from what the queue left.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include "core/progress.hpp"
#include "dictionary/detail/four_ary_heap.hpp"
#include "dictionary/discover.hpp"
#include "similarity/align.hpp"

namespace urbandict::dictionary::detail {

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

// A (word, member) pair as measured: its distance, and its error if within eps (judge()).
struct measured {
  double distance = 0;  // compare(word, member).distance
  double error = 0;     // the sampled error held to eps
  bool within = false;  // error within eps and admissible
};

// The rule a member is held to under a word, given their alignment: its sampled error within
// eps, and admissible. No state: the parallel scans of the words' cover share it with the queue.
measured judge(const std::vector<similarity::prepared>& all, const options& o, std::size_t word, std::size_t member, const comparison& c);

class queue_run {
public:
  queue_run(const std::vector<similarity::prepared>& all, const std::vector<site>& sites, const options& o, const progress& p)
      : m_all(all), m_sites(sites), m_o(o), m_p(p), m_measured(all.size()), m_aligned(all.size()) {}

  discovery run(const std::vector<adjacency_edge>& adjacency);
  // The cut: the build's steps again, in order, with only the kept merges (o.eps is the cut's).
  discovery replay(const std::vector<adjacency_edge>& adjacency, const std::vector<tree_node>& tree, const std::vector<step_record>& steps);

  // ---- what the words' cover reads and changes (word_cover.hpp)
  // The class in `slot`, or null once it merged into another.
  const klass* live_class(std::uint32_t slot) const { return m_class_stamp[slot] != dead ? &m_classes[slot] : nullptr; }
  // The live cluster holding `structure`, and the cluster in a slot.
  std::uint32_t cluster_of(std::size_t structure) { return find_cluster(m_cluster_of[structure]); }
  const cluster& cluster_at(std::uint32_t slot) const { return m_clusters[slot]; }
  // A cluster slot's words change by `delta`: the count of word sites and their radii follow.
  void site_words_change(std::uint32_t cluster_slot, std::int64_t delta);
  std::size_t live_classes() const { return m_live_classes; }
  void set_live_classes(std::size_t words) { m_live_classes = words; }
  // A step of `kind` in out.steps, with the words, clusters and sites as they stand.
  void record(discovery& out, step_kind kind, double cost, double key);
  // The words and sites of a recorded step as they stand now.
  void restate(step_record& s) const;
  void count_compares(std::size_t compares) { m_compares += compares; }

private:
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
  struct choice {
    std::uint32_t rep = none;
    double key = 0, max_error = 0, sum_error = 0;
    std::vector<double> errors_a, errors_b;  // members of a, of b, to rep
  };

  // The words' search (word_cover.hpp) over what the queue left; the queue's counts after it.
  void finish(discovery& out);
  // The next join the queue holds (it holds no merges in a replay); false when none is left.
  bool replay_next_join(discovery& out);

  // ---- distances (pair_cache.cpp)
  comparison measure(std::size_t a, std::size_t b);
  // The member's error under the word, or nothing if it is not within eps (or not admissible).
  std::optional<double> error_under(std::size_t word, std::size_t member);
  // The rotation search and the sampled error of a (word, member) pair, measured once: the
  // queue asks for the same representatives again each time one of two neighbours merges.
  measured pair(std::size_t word, std::size_t member);
  // The pair's entry in the cache, or null if it was never measured.
  const measured_entry* measured_before(std::size_t word, std::size_t member) const;
  // The pair (lo, hi)'s search in the cache, or null if it was never made (as measured_before).
  const aligned_entry* aligned_before(std::size_t lo, std::size_t hi) const;
  // compare(a, b), searched once per unordered pair: compare() always searches the pair from
  // the lower structure id and turns the rotation back for the other order, so doing the same
  // here gives compare(b, a) bit for bit without a second search.
  comparison aligned(std::size_t a, std::size_t b);

  // ---- slots
  std::uint32_t find_class(std::uint32_t s) {
    while (m_class_parent[s] != s) s = m_class_parent[s] = m_class_parent[m_class_parent[s]];
    return s;
  }
  std::uint32_t find_cluster(std::uint32_t s) {
    while (m_cluster_parent[s] != s) s = m_cluster_parent[s] = m_cluster_parent[m_cluster_parent[s]];
    return s;
  }
  void initialise(discovery& out);

  // ---- the queue (queue.cpp)
  // The exact k nearest neighbours of every structure; the pairs within eps become merges.
  void offer_merges(discovery& out);
  void offer_joins(const std::vector<adjacency_edge>& adjacency);
  // The site term: 1 / (1 + the words in the structure's cluster other than `skip_a`, `skip_b`).
  double site_term(std::uint32_t structure, std::uint32_t skip_a, std::uint32_t skip_b);
  // The best legal representative of the union of classes a and b, if any.
  std::optional<choice> evaluate_merge(std::uint32_t a, std::uint32_t b);
  void offer_merge(std::uint32_t a, std::uint32_t b);
  double union_radius(const cluster& x, const cluster& y) const;
  void offer_join(std::uint32_t a, std::uint32_t b);
  void execute_merge(discovery& out, std::uint32_t a, std::uint32_t b, choice&& c, double key);
  // offer_merge() reads, for each neighbour, its class, then its representative's spectra and
  // pair cache: misses that each wait for the one before, a sixth of the queue's time (the
  // bound's few hundred operations are not). Asked for all the neighbours first, stage by
  // stage, the loads of one stage overlap. Only hints: nothing is read that would not be.
  void prefetch_offers(const std::vector<std::uint32_t>& slots);
  void execute_join(discovery& out, std::uint32_t a, std::uint32_t b, double key);
  // An entry whose slots have merged or joined since it was made: merges and joins hold
  // slots as they were, and a merged slot has a new stamp and its own entries.
  bool stale(const operation& op) const {
    const std::vector<std::uint32_t>& stamp = op.join ? m_cluster_stamp : m_class_stamp;
    return stamp[op.a] != op.va || stamp[op.b] != op.vb;
  }
  void drain(discovery& out);
  // Whether a large union's entry still leads once its representatives are measured one under
  // the other; if not, it goes back keyed by what they gave, or is dropped (drain()).
  bool still_leads(operation& op);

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

}  // namespace urbandict::dictionary::detail
