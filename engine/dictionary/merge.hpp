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
// all their spectra for every partition). Two passes over the blocks: reach() finds each
// member's 128 nearest candidates by their spectral bound over all blocks, measure() then
// compares and holds on the shapes those alone (in one pass, a block measured pairs that a
// later block's nearer candidates put out of the 128). What finish() gives is, for each
// member: those of its 128 nearest that are within eps by the spectra (the error sampled, as
// the words' cover of discover() measures them) and then held on the shapes; those just past
// eps that its shapes hold (for a member with few pairs); and its own word with its own error;
// nearest first, ties to the lower candidate. That is the same for any division into blocks.
// On every core; the same result for any number of threads.
class merge_pairing {
public:
  explicit merge_pairing(std::vector<own_word> own);
  // all = the candidates [offset, offset + first) of the merge, then every member. reach()
  // takes every block, in candidate order, each after the one before it; then measure() takes
  // them again, in any order.
  void reach(const std::vector<similarity::prepared>& all, std::size_t first, std::uint32_t offset, const options& o, const progress& p);
  void measure(const std::vector<similarity::prepared>& all, std::size_t first, std::uint32_t offset, const options& o, const progress& p);
  std::vector<std::vector<cover_entry>> finish();

private:
  struct member {
    std::vector<std::pair<double, std::uint32_t>> reached;  // {bound, candidate}: the nearest of the blocks reached so far
    std::vector<std::uint32_t> nearest;                     // then those candidates, ascending, for measure()
    std::vector<cover_entry> within, band;                  // held within eps: of those within by the spectra, of those just past
  };
  void check_block(const std::vector<similarity::prepared>& all, std::size_t first) const;
  std::vector<own_word> m_own;
  std::vector<member> m_members;
  std::uint32_t m_next = 0;      // the first candidate the next block reached may hold
  std::size_t m_measured = 0;    // the candidates of the blocks measured so far
  bool m_measuring = false;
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
