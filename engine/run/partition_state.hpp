#pragma once
// One partition of a build in partitions (run/partitioned_build.hpp): its structures read
// through its window, its own dictionary, and what the merge needs of it, kept as one file of
// the work directory. The file is what travels between a distributed build's workers: every
// worker reads the inputs by path and writes its partition's file, and the merge reads them
// all. The same file is written and read on one machine, so a distributed build and a local
// one write the same bytes.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/progress.hpp"
#include "dictionary/discover.hpp"
#include "dictionary/merge.hpp"
#include "geom/structures.hpp"
#include "partition/plan.hpp"
#include "run/algorithms/parameters.hpp"
#include "run/context.hpp"
#include "run/steps.hpp"

namespace urbandict::run {

struct partition_state {
  // What it was built from (partition_key): a merge refuses a file of another build.
  std::string key;
  std::uint32_t partition = 0;
  std::size_t count = 0;                      // its structures
  std::vector<std::int64_t> source_fids;      // per structure, in the order of source_fid
  std::vector<dictionary::own_word> own;      // per structure, its word: an index into candidates
  std::vector<dictionary::tree_node> tree;    // as discover() wrote it
  std::vector<dictionary::step_record> steps;
  std::int64_t words = 0, clusters = 0, word_sites = 0;  // after its queue and search
  // Its words and its queue's words, ascending by structure.
  std::vector<geom::structure> candidates;
  std::vector<std::size_t> candidate_index;     // each one's index among the partition's structures
  // Per structure, its site in the sites' plane of the whole city; the adjacency among its
  // structures (indices among them): the merge grows the city's clusters from these.
  std::vector<dictionary::site> sites;
  std::vector<dictionary::adjacency_edge> adjacency;
  io::window extent;  // the envelope of its structures, in the layer's CRS
  std::vector<geom::rejected_feature> rejected;
  geom::assembly counts;  // the accepted, repaired and height counts of what it owns (no structures)
  structure_tally tally;
};

// Partition p's structures, read through its window and assembled, those it owns only, in the
// order of source_fid; its rejections and counts of what it owns. `geos` is the calling
// thread's context (c.geos on the run's thread): partitions may be built on several threads.
geom::assembly read_partition(const context& c, const geom::geos_context& geos, const partition::plan& plan, const geom::metric_frame& frame,
                              std::uint32_t p, const progress& progress);

// Partition p built on its own: signatures, candidates, its queue and words' cover. `centre`
// is the sites' plane's, the whole city's. Its structures, as assembled, are written to
// `structures_path` (save_structures) for the merge, which then need not read and assemble
// the inputs again. Reads c's request alone, so two threads may build two partitions at once,
// each with a GEOS context of its own.
partition_state build_partition(const algorithms::build_params& parameters, const context& c, const geom::geos_context& geos, const partition::plan& plan,
                                const geom::metric_frame& frame, const geom::point& centre, std::uint32_t p, const std::string& structures_path,
                                const progress& progress);

// What a partition's files are built from, as text: the build's parameters that shape them
// (all but where the outputs go and which step runs) and every input file's SHA-256.
std::string partition_key(const context& c, const partition::plan& plan);

// The plan of a distributed build, written by its plan step into the work directory and read
// by its partition and merge steps in place of planning again: each would otherwise read every
// centroid of the layers and hash every input file, which at a nation's thousand tasks would
// take longer than their builds. `centre` is the sites' plane's.
struct planned {
  partition::plan plan;
  geom::point centre;
};
std::string plan_file(const std::string& work_dir);
// What a plan is made from, as text: the build's parameters but for where the outputs go, which
// step runs and which partition.
std::string plan_key(const context& c);
void save_plan(const partition::plan& plan, const geom::point& centre, const std::string& key, const std::string& path);
// The plan in `path` if it was made for `key` of the inputs as they are now (each input file's
// size and modification time as when it was planned); nothing when there is no such file, or it
// is another build's, another version's or its inputs have changed since.
std::optional<planned> load_plan(const std::string& path, const std::string& key);

// The files of partition p in a work directory: its state, and its structures.
std::string partition_file(const std::string& work_dir, std::uint32_t p);
std::string structures_file(const std::string& work_dir, std::uint32_t p);

// The merge's pairs of partition p's structures with the candidate words, from the pairs to
// the instances: the cover reads only which structures each candidate covers, so their
// distances (4 bytes a pair; on disk 8 with the candidate, half a gigabyte at a diverse city
// of a million plots) wait there. Per structure in partition order, its {candidate, distance} pairs; whole or not at
// all; named by the merge (merge_name(): its process and its number there), so two merges in
// one work directory keep their own. load_pairs throws urbandict::error naming the file if it
// cannot be read.
std::string merge_name();
std::string pairs_file(const std::string& work_dir, std::uint32_t p, const std::string& merge);
void save_pairs(const std::vector<std::vector<std::pair<std::uint32_t, float>>>& pairs, const std::string& path);
std::vector<std::vector<std::pair<std::uint32_t, float>>> load_pairs(const std::string& path);

// A partition's structures, exactly as assembled (their geometry, local shapes and measures),
// written in blocks so that no block's encoding holds more than a few thousand at once; whole
// or not at all. load_structures reads them back in the same order, their geometry stowed
// (geom::stow_geometries): as WKB, parsed where it is needed.
void save_structures(const std::vector<geom::structure>& structures, const geom::geos_context& geos, const std::string& path);
std::vector<geom::structure> load_structures(const std::string& path);

// Writes the state to `path` whole or not at all (a temporary file renamed over it: a task
// that is run again replaces it). Throws urbandict::error(status::output).
void save_partition(const partition_state& state, const geom::geos_context& geos, const std::string& path);

// Reads what save_partition wrote; without `candidates`, all but the candidates' structures
// (candidate_index still says which they are). Throws urbandict::error(status::input_invalid)
// naming the file when it is missing, truncated or not of this version.
partition_state load_partition(const std::string& path, bool candidates = true);

}  // namespace urbandict::run
