// The class tree's levels (dictionary::tree_levels, level_for_words), on a tree written out by
// hand; the cut algorithm on real builds is in tests/integration/dictionary/cut_test.cpp.
#include <gtest/gtest.h>

#include <vector>

#include "dictionary/discover.hpp"

namespace urbandict {
namespace {

// A merged class may find a better representative than its parts had: a node formed below
// its parent's error. Its level is its subtree's largest error, so a cut between the two
// keeps neither (the parent could not form at that eps without the child).
TEST(CutLevels, ANodeIsAsHighAsTheLargestErrorBelowIt) {
  using dictionary::tree_node;
  //        7 (0.6)            leaves 1..4; node 5 = {1, 2} at 0.8, node 6 = {3, 4} at 0.3,
  //      /        \           node 7 = 5 + 6 at 0.6 under a better representative.
  //   5 (0.8)    6 (0.3)
  const std::vector<tree_node> tree = {{1, 5, 0, 1, 0.0, 0}, {2, 5, 1, 1, 0.0, 0}, {3, 6, 2, 1, 0.0, 0}, {4, 6, 3, 1, 0.0, 0},
                                       {5, 7, 0, 2, 0.8, 2}, {6, 7, 2, 2, 0.3, 1}, {7, 0, 1, 4, 0.6, 3}};
  const auto levels = dictionary::tree_levels(tree);
  EXPECT_EQ(levels, (std::vector<double>{0, 0, 0, 0, 0.8, 0.3, 0.8}));
  EXPECT_EQ(dictionary::level_for_words(tree, levels, 4, 4), 0.0);
  EXPECT_EQ(dictionary::level_for_words(tree, levels, 4, 3), 0.3);
  EXPECT_EQ(dictionary::level_for_words(tree, levels, 4, 2), 0.8);  // not 0.6: node 7 needs node 5
  EXPECT_EQ(dictionary::level_for_words(tree, levels, 4, 1), 0.8);
  // Without the root, one word is more than the tree can give.
  const std::vector<tree_node> two_roots(tree.begin(), tree.begin() + 6);
  EXPECT_FALSE(dictionary::level_for_words(two_roots, dictionary::tree_levels(two_roots), 4, 1).has_value());
}

}  // namespace
}  // namespace urbandict
