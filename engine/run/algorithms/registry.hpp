#pragma once
// The algorithms of schemas/v1/algorithms.json, each once: its id, the parameters it takes, what
// a run of it needs before its work (a cut plan, a dictionary, output targets) and the function
// that runs it. run.cpp looks an algorithm up here once; nothing else compares its name.
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/progress.hpp"
#include "run/context.hpp"

namespace urbandict::run::algorithms {

struct entry {
  std::string_view id;
  std::span<const std::string_view> parameters;  // the names the schema lists for it, in its order
  // Reads parcels or buildings and assembles them into structures (all but export and report,
  // which read a result only).
  bool reads_layers = false;
  // Writes result GeoPackages (build, cut, synthesize): their targets are checked before the work.
  bool writes_result = false;
  // Runs the build's pipeline on the build's request of the result it cuts (cut).
  bool needs_cut_plan = false;
  // Reads the dictionary of a result, and the parameters it was built with, before any work
  // (synthesize).
  bool needs_style = false;
  // The results a run writes, for a request (the build's, for a cut) already checked; null
  // when it writes none.
  std::vector<eps_result> (*results)(const request::run_request& request) = nullptr;
  // Runs it on a prepared run; returns the JSON report's text. Throws urbandict::error.
  std::string (*run)(context& context, const progress& progress) = nullptr;
};

// Every algorithm, in the schema's order.
std::span<const entry> entries();

// The entry of an algorithm the request module has accepted. Throws
// urbandict::error(status::internal) for an id without one (a schema and a registry apart).
const entry& find(std::string_view id);

}  // namespace urbandict::run::algorithms
