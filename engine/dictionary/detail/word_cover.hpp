#pragma once
// The words' cover over the eps-graph (discover.hpp), after the queue: the candidate words and
// the scan that finds every structure's cover pairs (cover_scan.cpp); the cover's choice by
// local search (cover_choice.cpp, on cover.hpp's heuristics); its mending where the shapes
// refuse what the spectra accepted (cover_mending.cpp); then every structure under its word,
// and the sites numbered (word_assignment.cpp). Candidates are numbered 0..candidates-1
// (cover_entry::candidate), in the order of their representatives.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "core/progress.hpp"
#include "core/stage_clock.hpp"
#include "dictionary/cover.hpp"
#include "dictionary/detail/families.hpp"
#include "dictionary/detail/queue.hpp"
#include "dictionary/discover.hpp"
#include "similarity/align.hpp"

namespace urbandict::dictionary::detail {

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
inline bool nearer_first(const cover_entry& x, const cover_entry& y) {
  return x.distance < y.distance || (x.distance == y.distance && x.candidate < y.candidate);
}

class word_cover {
public:
  // `queue` drained (or replayed) into `out`, whose tree it wrote.
  word_cover(queue_run& queue, const std::vector<similarity::prepared>& all, const options& o, const progress& p, discovery& out)
      : m_queue(queue), m_all(all), m_o(o), m_p(p), m_out(out) {}
  // The words, the instances and the sites into `out`; the search's timings into out.stats.
  void run();

private:
  // ---- the candidates and their scan (cover_scan.cpp)
  // The queue's words, numbered by representative, and each structure's word and error there.
  void gather_queue_words();
  // Candidate words: every structure on a layer small enough to measure its whole eps-graph,
  // else the queue's words and the families' representatives.
  void choose_candidates();
  // Every candidate within eps of every structure, into m_cover.
  void scan();
  // The queue's own answer is always there, even where the scan's bounds would have cut it.
  void keep_queue_answers();

  // ---- the cover (cover_choice.cpp)
  void choose_cover();
  cover_problem problem_of_cover() const;
  // With lambda > 0, words traded against sites (lambda 0: `chosen` as it is).
  std::vector<std::uint32_t> steered(const cover_problem& problem, std::vector<std::uint32_t> chosen, int iterations);
  // The families' own set cover, completed on the structures.
  std::vector<std::uint32_t> cover_families(const cover_problem& structures) const;

  // ---- the shapes' checks (cover_mending.cpp)
  void mend();
  // Structure s under its nearest chosen word whose shapes hold it, its refused pairs taken out.
  void hold(std::size_t s, std::atomic<std::size_t>& failures, std::atomic<std::size_t>& checks);
  // The alignment of s under the word represented by r, with the error it is held to: the
  // spectra's sampled error, and its shapes' when they are checked.
  comparison instance_under(std::size_t r, std::size_t s, bool turns = true) const;

  // ---- the words (word_assignment.cpp)
  // The words the local search dropped, as one step of the curves; and the sites they leave.
  void retire_words();
  void assign();
  void settle_shape_failures();
  // The word a structure whose word failed the shape check moves to, with its alignment.
  std::optional<std::size_t> another_word(std::size_t s, comparison& alignment);
  // The words ordered by representative again, the instances renumbered.
  void order_words();
  void number_sites();
  // The site of structure r's cluster, without its words (m_out.cluster_of numbered).
  cluster_site site_of(std::size_t r) const;
  const cover_entry* best_other(std::uint32_t s, std::uint32_t skip) const;

  queue_run& m_queue;
  const std::vector<similarity::prepared>& m_all;
  const options& m_o;
  const progress& m_p;
  discovery& m_out;
  stage_clock m_clock;
  std::vector<std::uint32_t> m_queue_rep;  // the queue's words' representatives, ascending
  std::vector<std::int64_t> m_node_of;     // class node of a queue representative
  std::vector<std::uint32_t> m_own;        // each structure's queue representative
  std::vector<double> m_own_error;
  bool m_full = false;                     // every structure a candidate
  bool m_with_families = false;
  family_cut m_families;
  std::vector<std::uint32_t> m_candidate_rep;  // per candidate, its structure
  std::vector<std::uint32_t> m_candidate_of;   // per structure, its candidate or none
  std::size_t m_candidates = 0;
  std::vector<std::vector<cover_entry>> m_cover;  // per structure, its candidates within eps, nearest first
  std::vector<std::uint32_t> m_queue_words, m_chosen;
  std::vector<comparison> m_held;
  std::vector<std::uint32_t> m_held_by;  // the candidate whose alignment m_held is
  std::vector<bool> m_alive;             // per candidate, whether it is chosen
  std::vector<std::uint32_t> m_final_index;  // per candidate, its index in out.words, or none
  std::vector<char> m_failed;            // per structure, whether its word failed the shapes
};

}  // namespace urbandict::dictionary::detail
