#pragma once
// Dictionary discovery (the paper's sections 3.1, 3.2 and 4): equivalence classes and spatial
// clusters grow bottom-up from one priority queue of operations; then a local search on the
// eps-graph chooses the fewest words (cover.hpp).
//
// - A class starts as one structure. Merging two classes is legal only if every member of the
//   merged class lies within eps of its new representative (by similarity::sampled_error of
//   similarity::compare), so the dictionary guarantees the error bound for every structure.
//   The representative is a real member: the legal candidate with the least key, then the
//   least total error (the medoid), then the lowest index. Candidates: every member when the
//   merged class is small (medoid_limit); else the larger class's representative, and the
//   smaller's only if that fails (trying both would cost the larger class's size in
//   comparisons, for a choice the local search revisits anyway).
// - Merge candidates come from each structure's exact k nearest neighbours within eps.
// - A cluster starts as one structure and joins adjacent ones (touching, or within the
//   adjacency gap), while its radius stays within cluster_radius_max_m.
// - One queue orders both: a merge's key is (1 - lambda) x error / eps + lambda x site term,
//   the site term being 1 / (1 + the other words in the representative's cluster), so with
//   lambda > 0 representatives gather in clusters that already hold words (compact word
//   sites); a join's key is its radius / cluster_radius_max_m. lambda = 0 is instancing only.
//   Merge entries are lazy: keyed by a lower bound, measured when they reach the top.
// - Then the local search: the candidate words are every structure (up to full_graph_limit
//   structures) or the queue's words and the representatives of its families (the class tree
//   cut at a tenth of eps); each structure's candidates within reach come from a k-d tree of
//   their spectra (similarity::candidate_index); the queue's cover, greedy set cover and the
//   families' own cover are improved (cover.hpp) and the smallest kept; with lambda > 0 words
//   are traded against sites, with lambda 0 moved nearer their structures. Every structure
//   finally belongs to its nearest remaining word within eps, held to its error on the shapes
//   when options::held_alignment is set: a cover pair the shapes refuse leaves the problem and
//   the cover is mended around it before the words are final.
// Every step is deterministic: ties break by index, never by address or thread timing.
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "core/progress.hpp"
#include "dictionary/sites.hpp"
#include "similarity/align.hpp"

namespace urbandict::dictionary {

struct options {
  double eps = 1.0;                    // in the units of compare_options (metres, or relative)
  double lambda = 0.0;                 // weight of compact word sites against the merge error
  double cluster_radius_max_m = 150.0;
  int candidates = 32;                 // nearest neighbours per structure offered as merges
  // Merged classes up to this size try every member as representative. 2 (a pair takes the
  // better of its two): larger limits make more comparisons and change representatives more
  // often, each change re-offering the class's neighbours, for no fewer words after the local
  // search (the measurement of the change from 8 to 2 is in NEWS.md).
  int medoid_limit = 2;
  bool retire = true;                  // the final local search
  int full_graph_limit = 4096;         // up to this many structures, every structure is a candidate word
  int threads = 0;                     // 0: one per hardware thread; results never depend on it
  similarity::compare_options compare;
  // Further conditions on a member under a word (e.g. a minimum IoU); null: none.
  std::function<bool(std::size_t word, std::size_t member, const similarity::comparison&)> admissible;
  // The alignment a member is finally written with under a word, given found = compare(word,
  // member), its distance the error it is held to (reconstruct::held_alignment: the error
  // measured on the shapes, the rotation adjusted where that helps, turned only when `turns`);
  // null: found with its sampled error. The words' cover also asks it of the pairs the spectra
  // put just past eps, several words in a row for one member. A structure whose word fails it
  // moves to another word that passes, or becomes a word itself. Called from several threads.
  std::function<similarity::comparison(std::size_t word, std::size_t member, const similarity::comparison& found, bool turns)> held_alignment;
};

struct tree_node {
  std::int64_t node = 0;            // leaves 1..N are the structures (index + 1); merges follow
  std::int64_t parent = 0;          // 0: a root
  std::size_t representative = 0;   // structure index
  std::size_t members = 1;
  double formed_at_error = 0;       // the largest member error when the node formed
  std::int64_t step = 0;            // the queue step that formed it (0 for leaves)
};

enum class step_kind { merge, join, retire };

struct step_record {
  std::int64_t step = 0;
  step_kind kind = step_kind::merge;
  double cost = 0;                 // merge: largest member error; join: the cluster's radius (m); retire: 0
  double key = 0;                  // the queue key it was taken at (retire: 0)
  std::int64_t words = 0;          // after the step
  std::int64_t clusters = 0;
  std::int64_t word_sites = 0;     // clusters holding at least one word
  double mean_site_radius_m = 0;
};

struct word {
  std::size_t representative = 0;  // structure index
  std::vector<std::size_t> members;  // structure indices, ascending (the representative included)
  double max_error = 0, mean_error = 0;
  std::int64_t cluster = 0;        // cluster id of its site
  std::int64_t node = 0;           // tree node of the class the queue formed around it
};

struct instance {
  std::size_t word = 0;            // index into words
  similarity::comparison alignment;  // compare(representative, structure): lays the word onto it
};

struct cluster_site {
  std::int64_t id = 0;
  std::vector<std::size_t> structures;  // every structure in the cluster, ascending
  std::vector<std::size_t> words;       // indices into words
  std::size_t served = 0;               // structures instantiated from its words
  double radius_m = 0;
  double x = 0, y = 0;                  // centre in the sites' plane
};

struct statistics {
  std::size_t candidate_pairs = 0;     // distinct nearest-neighbour pairs within eps
  std::size_t compares = 0;            // compare() calls after the neighbour search
  std::size_t neighbour_compares = 0;
  std::size_t merges = 0, joins = 0, retired = 0;
  std::size_t shape_moved = 0;         // instances that failed their word's shape check and moved to another word
  std::size_t shape_words = 0;         // structures that became words of their own by it
  std::size_t shape_mended = 0;        // cover pairs the spectra accepted and the shapes refused, taken out before the words were final
  std::size_t words_after_queue = 0;
  double neighbours_s = 0, queue_s = 0, search_s = 0;  // wall time of the stages (reports only)
  // The search's parts: the cover pairs' scan, the set cover's search, the shapes' checks and mending.
  double scan_s = 0, cover_s = 0, mend_s = 0;
};

struct discovery {
  std::vector<word> words;             // ordered by representative index
  std::vector<instance> instances;     // one per structure
  std::vector<tree_node> tree;
  std::vector<step_record> steps;
  std::vector<cluster_site> sites;     // the clusters that hold words, by id
  std::vector<std::int64_t> cluster_of;  // per structure, its cluster id (1..)
  // The queue's words (its classes' representatives before the words' cover), ascending. A
  // partition of a build in partitions offers them, with its words, to the city's merge. Not
  // its families' representatives: on a diverse city nearly every structure is one, and
  // the merge spent most of its time and memory on them for a handful of words (NEWS.md).
  std::vector<std::size_t> offered;
  statistics stats;
};

// `sites` and `all` are in the same order; `adjacency` from dictionary::adjacency.
discovery discover(const std::vector<similarity::prepared>& all, const std::vector<site>& sites,
                   const std::vector<adjacency_edge>& adjacency, const options& o, const progress& p);

// ---- Cutting a stored class tree at a smaller eps (the cut algorithm)
//
// A node's formed_at_error is its members' largest error under its own representative, and is
// not monotone along ancestors: a merged class may find a better representative than either
// part had. A node exists in a run at eps' only if every merge below it was legal there, so
// its level is the largest formed_at_error in its subtree; levels are monotone, and the cut at
// eps' keeps the nodes whose level is at most eps'. Every kept node's members lie within its
// formed_at_error <= level <= eps' of its representative, so the guarantee holds at eps'.

// Per node of `tree` (in node order: leaves 1..N, then merges, children before parents).
std::vector<double> tree_levels(const std::vector<tree_node>& tree);

// The smallest level at which the tree has at most `words` classes, or nothing when even its
// roots are more. `levels` from tree_levels; `structures` the leaves.
std::optional<double> level_for_words(const std::vector<tree_node>& tree, const std::vector<double>& levels, std::size_t structures,
                                      std::size_t words);

// The dictionary of the tree cut at o.eps: the build's steps replayed in their order, the
// merges of the kept nodes only (never measured again: each takes its recorded representative
// and cost) and the joins, which the queue takes independently of the words (a join's key and
// legality are its radius), so they are grown again from `sites` and `adjacency` and come out
// the same (a partitioned build's steps hold its partitions' joins: the city's are grown, across
// the partitions' borders, the ones past its recorded joins after the last merge). Then each structure is laid onto its class's representative by one compare() and
// sampled_error() (what the instances need: rotation, mirror and error). No local search.
// `tree` and `steps` as discover() wrote them (representatives as structure indices).
// Throws std::invalid_argument if the tree or steps do not fit the structures.
discovery cut(const std::vector<similarity::prepared>& all, const std::vector<site>& sites, const std::vector<adjacency_edge>& adjacency,
              const std::vector<tree_node>& tree, const std::vector<step_record>& steps, const options& o, const progress& p);

}  // namespace urbandict::dictionary
