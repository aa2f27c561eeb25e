#pragma once
// The cut algorithm's plan: the result it cuts, read once (io::read_result), and the build
// request that result came from. The run then goes through the build's own pipeline on the
// build's inputs and parameters, with the stored class tree cut (dictionary::cut) in place of
// the neighbour search and the queue.
#include <cstdint>
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>

#include "dictionary/discover.hpp"
#include "geom/structures.hpp"
#include "io/result_source.hpp"
#include "request/request.hpp"
#include "run/algorithms/parameters.hpp"

namespace urbandict::run {

struct cut_plan {
  io::result_dataset source;
  request::run_request build;  // the build's request, with the cut's output and overwrite
  std::optional<double> eps;   // one of the two, as asked
  std::optional<std::int64_t> words;
  nlohmann::json inputs;       // per input role: {"path", "found"}, the path the cut reads it from and which form that was
};

// The stored tree with its representatives as indices of the assembled structures, and the
// level to cut it at.
struct tree_cut {
  std::vector<dictionary::tree_node> tree;
  std::vector<dictionary::step_record> steps;
  double eps = 0;
  nlohmann::json report;  // the report's "cut" section
};

// Reads the result named by the cut's parameters. Throws urbandict::error naming the result.
cut_plan plan_cut(const algorithms::cut_params& cut);

// Throws urbandict::error(status::input_invalid) unless every input file the run just read
// has the size and SHA-256 the result recorded: the tree is only valid for those bytes.
// `inputs` is the report's "inputs" section.
void check_same_inputs(const cut_plan& plan, const nlohmann::json& inputs);

// The tree and steps for the structures just assembled (the same as the build's, or an error),
// and the level: the asked eps (at most the result's), or the smallest level with at most the
// asked number of words.
tree_cut resolve_cut(const cut_plan& plan, const geom::assembly& built);

}  // namespace urbandict::run
