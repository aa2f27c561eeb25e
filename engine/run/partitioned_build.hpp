#pragma once
// build in partitions (build --partition-size N): the structures split by a k-d split of
// their centroids (partition/plan.hpp), each partition read through an OGR spatial filter and
// built on its own (signatures, candidates, its dictionary), then a merge that covers every
// structure of the city with the union of the partitions' words (dictionary/merge.hpp), held
// to eps on the shapes as a build holds its own, and writes the result's layers partition by
// partition. One partition's structures are held at a time on each thread that builds
// partitions, with every partition's words: the memory is set by N, the threads and the
// number of words, not by the city's size.
//
// The result has the layers of a build. What differs: structure ids run partition by
// partition (in the order of source_fid within each); the class tree holds each partition's
// tree as a subtree, and the steps each partition's queue in turn. The clusters are grown
// across the partitions' borders, as a build grows them (run/detail/partitioned_clusters.hpp).
#include <cstddef>
#include <optional>
#include <string>

#include "core/progress.hpp"
#include "run/algorithms/parameters.hpp"
#include "run/context.hpp"

namespace urbandict::run {

// A layer with more features than this is built in partitions of auto_partition_size when no
// partition_size is given.
inline constexpr std::size_t auto_partition_above = 2000000;
inline constexpr std::size_t auto_partition_size = 500000;

// The partitions' size for this build: partition_size, else auto_partition_size for a frame
// layer above auto_partition_above features, else none (one build of the whole layer).
std::optional<std::size_t> partition_size_for(const algorithms::build_params& parameters, const context& c);

// What one partition's build holds a structure, at most, as measured on cities with buildings
// (docs/benchmarks.md: 12 to 15 KB): the partitions built at once must fit beside each other.
inline constexpr double partition_bytes_per_structure = 16.0 * 1024;

// How many partitions of at most `size` structures a machine of `physical_bytes` builds at
// once: one per thread, no more than there are partitions, and no more than half its memory
// holds (at least one).
std::size_t partitions_at_once(std::size_t threads, std::size_t partitions, std::size_t size, double physical_bytes);

// The build in partitions of about `size` structures; returns the report's text.
std::string partitioned_build(const algorithms::build_params& parameters, context& c, std::size_t size, const progress& progress);

}  // namespace urbandict::run
