#pragma once
// Choosing the fewest words: every structure must lie within eps of a word, which is a set
// cover over the eps-graph (a candidate word covers the structures within eps of it). The
// queue's classes are one answer; greedy set cover is another; both are then improved by
// local search: drop a word whose structures are all covered by other words, and replace two
// or more words by one candidate that covers everything only they covered. Deterministic:
// ties go to the lower candidate index.
#include <cstdint>
#include <vector>

namespace urbandict::dictionary {

struct cover_problem {
  std::size_t elements = 0;                          // structures 0..elements-1
  std::vector<std::vector<std::uint32_t>> covers;    // per candidate: the elements it covers, ascending
};

// Greedy set cover: the candidate covering most uncovered elements first (lazy evaluation).
std::vector<std::uint32_t> greedy_cover(const cover_problem& problem);

// Local search from `chosen` (a cover): removes redundant candidates, then applies improving
// swaps (one new candidate for two or more chosen ones) until none is left or `rounds` pass.
// `order` ranks candidates for removal (lower first), e.g. by how few elements they cover.
std::vector<std::uint32_t> improve_cover(const cover_problem& problem, std::vector<std::uint32_t> chosen, int rounds = 8);

// Whether `chosen` covers every element.
bool is_cover(const cover_problem& problem, const std::vector<std::uint32_t>& chosen);

// `chosen` with what it leaves uncovered covered greedily: the candidate covering most of it
// first, ties to the lower index. Elements no candidate covers stay uncovered. Ascending.
std::vector<std::uint32_t> complete_cover(const cover_problem& problem, std::vector<std::uint32_t> chosen);


// A candidate within reach of an element, and how far (e.g. a word's error on a structure).
struct cover_entry {
  double distance;
  std::uint32_t candidate;
  bool held = false;  // the distance measured on the shapes, not the spectra's estimate
};

// Keeps `chosen` a cover of the same size and lowers the weighted sum over the elements of the
// distance to their nearest chosen candidate: a chosen candidate is replaced by one that covers
// every element only it covered, when that lowers the sum most, candidate by candidate in index
// order, `rounds` times over. near[e] lists the candidates covering element e (those of
// problem.covers) with their distances; weight[e] is e's weight. Deterministic: ties go to the
// lower index.
std::vector<std::uint32_t> recentre_cover(const cover_problem& problem, const std::vector<std::vector<cover_entry>>& near,
                                          const std::vector<double>& weight, std::vector<std::uint32_t> chosen, int rounds = 2);

// Compact word sites (lambda > 0): keeps the number of words and moves words into sites that
// hold more words. A chosen word alone in its site (or in a poorer one) is replaced by another
// candidate covering everything only it covered, standing in the richest site that has one.
// site[c] is candidate c's site (cluster) id, 0..sites-1.
std::vector<std::uint32_t> reseat_cover(const cover_problem& problem, std::vector<std::uint32_t> chosen,
                                        const std::vector<std::uint32_t>& site, std::size_t sites);


// Iterated local search from a cover: `iterations` times, drop two nearby words (one chosen
// at random, one that shares a structure with it), cover again greedily, drop what became
// redundant, and keep the result unless it has more words. Returns the best cover seen.
// The random choices come from a fixed seed: the same problem gives the same cover.
// (iterated_cover.cpp; the others in cover.cpp.)
std::vector<std::uint32_t> iterated_cover(const cover_problem& problem, std::vector<std::uint32_t> chosen, int iterations,
                                          const std::vector<std::uint32_t>* site = nullptr, std::size_t sites = 0,
                                          double site_cost = 0.0);

}  // namespace urbandict::dictionary
