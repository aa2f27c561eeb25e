// How many partitions a machine builds at once: one per thread, no more than the partitions,
// and no more than half the machine's memory holds at what a partition's build needs a
// structure; never none.
#include <gtest/gtest.h>

#include "run/partitioned_build.hpp"

namespace urbandict::run {
namespace {

constexpr double gib = 1024.0 * 1024 * 1024;

TEST(PartitionsAtOnce, OnePerThreadWhereTheMemoryHoldsThem) {
  // This machine's case: 2 threads, 16 partitions of 62 500, 24 GiB.
  EXPECT_EQ(partitions_at_once(2, 16, 62500, 24 * gib), 2u);
  EXPECT_EQ(partitions_at_once(8, 3, 62500, 64 * gib), 3u);  // no more than the partitions
  EXPECT_EQ(partitions_at_once(1, 16, 62500, 24 * gib), 1u);
}

TEST(PartitionsAtOnce, NoMoreThanHalfTheMemoryHolds) {
  // 8 threads, the automatic partitions of 500 000 (about 8 GB each), 16 GiB: one at a time.
  EXPECT_EQ(partitions_at_once(8, 10, 500000, 16 * gib), 1u);
  // 64 GiB: half of it holds four.
  EXPECT_EQ(partitions_at_once(8, 10, 500000, 64 * gib), 4u);
  // Even a partition larger than the memory is built, one at a time.
  EXPECT_EQ(partitions_at_once(8, 10, 100000000, 16 * gib), 1u);
  // A system that does not say its memory: one per thread.
  EXPECT_EQ(partitions_at_once(4, 10, 500000, 0), 4u);
}

}  // namespace
}  // namespace urbandict::run
