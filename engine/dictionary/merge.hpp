#pragma once
// The merge of a partitioned build (run/partitioned_build.cpp): each partition's dictionary
// offers its words as candidates, every structure of the city is measured against them
// through the similarity index, and one set cover over all the partitions' pairs chooses the
// city's words. The partitions' own answers are always among a structure's pairs, so the
// merge's cover exists and is never larger than the union of the partitions' words.
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "core/progress.hpp"
#include "dictionary/cover.hpp"
#include "dictionary/discover.hpp"

namespace urbandict::dictionary {

// A structure's own answer in its partition: its word (a candidate index) and its error there.
struct own_word {
  std::uint32_t candidate = 0;
  double error = 0;
};

// For each member m of all[first..] (one partition's structures, after the candidates
// all[0..first)): the candidates within eps of it by the spectra (the error sampled, as the
// words' cover of discover() measures them) and then held on the shapes, at most crowd_limit
// nearest by their spectral bound, those just past eps that its shapes hold (for a member with
// few pairs), and its own word with its own error; nearest first, ties to the lower candidate. On every
// core; the same result for any number of threads.
std::vector<std::vector<cover_entry>> merge_pairs(const std::vector<similarity::prepared>& all, std::size_t first,
                                                  const std::vector<own_word>& own, const options& o, const progress& p);

// Per candidate of `all`, the lowest candidate it duplicates (itself if none): two
// partitions that saw copies of one shape each offer it, and the merge needs it once. A
// candidate duplicates a lower one when their sampled error, at their spectra's alignment, is
// at most `tolerance` (and the lower one duplicates none). What the merge then claims of the
// duplicate's pairs the instances hold on the shapes again, so the guarantee does not rest on
// the tolerance. On every core; the same result for any number of threads.
std::vector<std::uint32_t> duplicate_of(const std::vector<similarity::prepared>& all, double tolerance, const options& o, const progress& p);

// The fewest candidates that cover every element: greedy set cover or `partitions_words`
// (the partitions' own answer, a cover), improved by local search as discover() improves its
// own. Deterministic.
std::vector<std::uint32_t> merge_cover(const cover_problem& problem, std::vector<std::uint32_t> partitions_words);

}  // namespace urbandict::dictionary
