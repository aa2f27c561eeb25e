#pragma once
// The parts of a build in partitions (run/partitioned_build.cpp) that are made from what each
// partition kept: the class tree, the steps, the inputs and the metrics of the city; and its
// work folder and sites' plane (its metrics are dictionary_stages.hpp's metric_sums). Internal to the build's run: nothing outside engine/run/
// includes this.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "dictionary/discover.hpp"
#include "dictionary/merge.hpp"
#include "geom/metric_frame.hpp"
#include "geom/structures.hpp"
#include "io/layer_writer.hpp"
#include "partition/plan.hpp"
#include "request/request.hpp"

namespace urbandict::run::detail {

// What the merge keeps of a partition between its reads.
struct partition_record {
  std::size_t first = 0;  // the city's index of its first structure (the merge's element)
  std::size_t count = 0;
  std::vector<std::int64_t> source_fids;
  std::vector<std::int64_t> ids;  // per structure, its id in the city: 1..N in the order of source_fid
  std::vector<dictionary::own_word> own;  // per structure, its word among the candidates
  std::int64_t words = 0, clusters = 0, word_sites = 0;  // after its queue and search
};

// A partition's class tree and steps, as its file holds them: the merge reads them again for
// the city's tables rather than hold them (two of each a structure).
struct partition_history {
  std::vector<dictionary::tree_node> tree;
  std::vector<dictionary::step_record> steps;
};
using history_loader = std::function<partition_history(std::size_t partition)>;

// The city's class tree and steps, written in blocks. The tree: leaves 1..N are the
// structures by id (rows 1..N), the partitions' merges follow in partition order, each step
// numbered after the steps before: every partition's tree is a subtree of the table. The steps:
// the partitions' in turn, the words and clusters after each the partition's own plus the
// partitions before it as they ended and those after it as they began (every structure its own
// class and cluster); then `merged`, the merge's step. Each partition's history is loaded twice.
// Returns the rows of each.
std::pair<std::int64_t, std::int64_t> write_city_history(io::output_dataset& output, const std::vector<partition_record>& partitions,
                                                         std::size_t structures, dictionary::step_record merged, const history_loader& history);

// The report's inputs section: the layers as the plan read them, every feature, and what the
// partitions (all, or the one a step built) accepted, repaired and rejected.
nlohmann::json partition_inputs_json(const request::inputs& in, const partition::plan& plan, const geom::assembly& counts,
                                     const std::vector<geom::rejected_feature>& rejected);

// A folder of the system's temporary directory, removed with everything in it. Throws
// urbandict::error(status::output) when it cannot be made.
struct scratch_folder {
  scratch_folder();
  ~scratch_folder();
  scratch_folder(const scratch_folder&) = delete;
  scratch_folder& operator=(const scratch_folder&) = delete;
  std::string path;
};

// The centre of the sites' plane (longitude, latitude): the frame layer's mean centroid, the
// longitudes' as directions, as a build of the whole layer centres it. `centroids` in the
// frame's CRS.
geom::point plane_centre(const geom::metric_frame& frame, const std::vector<std::pair<double, double>>& centroids);

}  // namespace urbandict::run::detail
