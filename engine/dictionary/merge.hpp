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

// The pairs of one partition's members with the candidate words, gathered a block of
// candidates at a time, so that only one block's spectra and bounds are held beside the
// partition's (the candidates are a tenth of a diverse city, and the merge would otherwise hold
// all their spectra for every partition). What finish() gives is, for each member: the
// candidates within eps of it by the spectra (the error sampled, as the words' cover of
// discover() measures them) and then held on the shapes, of the 128 nearest by their spectral
// bound over all blocks; those just past eps that its shapes hold (for a member with
// few pairs); and its own word with its own error; nearest first, ties to the lower candidate.
// That is the same for any division into blocks, but for a member whose 128 nearest leave out
// pairs that an earlier block counted towards its having enough pairs (a member with more than
// 128 candidates within reach, and few of them held). On every core; the same
// result for any number of threads.
class merge_pairing {
public:
  explicit merge_pairing(std::vector<own_word> own);
  // all = the candidates [offset, offset + first) of the merge, then every member; the blocks
  // in candidate order, each after the one before it.
  void add_block(const std::vector<similarity::prepared>& all, std::size_t first, std::uint32_t offset, const options& o, const progress& p);
  std::vector<std::vector<cover_entry>> finish();

private:
  // A pair held on the shapes, with the spectral bound it was reached at.
  struct reached_pair {
    double bound;
    cover_entry entry;
  };
  struct member {
    std::vector<std::pair<double, std::uint32_t>> reached;  // {bound, candidate} of every block's nearest
    std::vector<reached_pair> within, band;                 // held within eps: of those within by the spectra, of those just past
  };
  static void keep_nearest(member& m);
  std::vector<own_word> m_own;
  std::vector<member> m_members;
  std::uint32_t m_next = 0;  // the first candidate the next block may hold
};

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
