#include "run/cut_run.hpp"

#include <filesystem>
#include <string>
#include <unordered_map>

#include "core/error.hpp"
#include "io/input_paths.hpp"

namespace urbandict::run {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

std::string figure(double v) {
  json j = v;
  return j.dump();
}

dictionary::step_kind kind_of(const std::string& kind, const std::string& what) {
  if (kind == "merge") return dictionary::step_kind::merge;
  if (kind == "join") return dictionary::step_kind::join;
  if (kind == "retire") return dictionary::step_kind::retire;
  throw error(status::input_invalid, what + ": a step of kind '" + kind + "' (not merge, join or retire)");
}

}  // namespace

cut_plan plan_cut(const algorithms::cut_params& cut) {
  cut_plan plan;
  const std::string& path = cut.result;
  plan.source = io::read_result(path);
  json parameters = plan.source.build_parameters;
  // Each input the build read, found again: relative to the result first (the result moved
  // with its inputs), then at its absolute path (the result moved alone). A result written
  // before both were recorded has the paths as the build was given them.
  plan.inputs = json::object();
  for (const char* role : {"parcels", "buildings", "raster"}) {
    if (!parameters.contains(role) || !parameters[role].is_string()) continue;
    const auto row = [&](const char* form) {
      const auto found = plan.source.run.find(std::string("input.") + role + "." + form);
      return found == plan.source.run.end() ? std::nullopt : std::optional<std::string>(found->second);
    };
    const std::string as_given = parameters[role];
    const auto relative = row("relative"), absolute = row("absolute");
    const auto resolved = io::resolve_input_path(path, relative, absolute, as_given);
    if (!resolved) {
      const std::string at = "at '" + absolute.value_or(as_given) + "'";
      const std::string where = relative ? "neither relative to it ('" + (fs::path(path).parent_path() / *relative).lexically_normal().string() + "') nor " + at : "not " + at;
      throw error(status::input_open, "the " + std::string(role) + " input of '" + path + "' is found " + where +
                                          ": move the result back beside its inputs, or build again");
    }
    const fs::path input = resolved->path;
    std::error_code ec;
    if (resolved->found == "as_recorded" && input.is_relative() && !fs::exists(input, ec))
      throw error(status::input_open, "the " + std::string(role) + " input '" + input.string() + "' of '" + path +
                                          "' is a relative path not found from here: run the cut in the directory the build ran in");
    parameters[role] = resolved->path;
    plan.inputs[role] = {{"path", resolved->path}, {"found", resolved->found}};
  }
  // The cut owns its outputs: the build's own HTML page (its report_html) is never inherited,
  // neither to be written over nor to be refused as existing; a page is written only when the
  // cut asks for one.
  parameters.erase("report_html");
  if (cut.report_html) parameters["report_html"] = *cut.report_html;
  parameters["output"] = cut.output;
  parameters["overwrite"] = cut.overwrite;
  try {
    plan.build = request::parse(json({{"algorithm", std::string(algorithms::build_params::id)}, {"parameters", parameters}}).dump());
  } catch (const error& e) {
    throw error(status::input_invalid, "result '" + path + "': the build request in its run table is not valid here: " + e.what());
  }
  plan.eps = cut.eps;
  plan.words = cut.words;
  return plan;
}

void check_same_inputs(const cut_plan& plan, const json& inputs) {
  for (const char* role : {"parcels", "buildings", "raster"}) {
    const std::string key = std::string("input.") + role + ".files";
    const auto recorded_text = plan.source.run.find(key);
    const bool read_now = inputs.contains(role);
    if (recorded_text == plan.source.run.end()) {
      if (read_now) throw error(status::input_invalid, "result '" + plan.source.path + "' records no " + role + " input, yet its request names one");
      continue;
    }
    const json recorded = json::parse(recorded_text->second, nullptr, false);
    if (!read_now || recorded.is_discarded() || !recorded.is_array())
      throw error(status::input_invalid, "result '" + plan.source.path + "': its run row " + key + " cannot be matched to the inputs read");
    const json& now = inputs[role]["files"];
    for (const auto& file : recorded) {
      if (!file.is_object() || !file.contains("path") || !file["path"].is_string())
        throw error(status::input_invalid, "result '" + plan.source.path + "', table 'run', row '" + key + "', field 'value': an entry is not a file {path, bytes, sha256}");
      // By file name, not path: the inputs may have moved with the result (or without it).
      const std::string name = fs::path(file["path"].get<std::string>()).filename().string();
      bool same = false;
      for (const auto& f : now)
        same = same || (fs::path(f["path"].get<std::string>()).filename().string() == name && f["bytes"] == file["bytes"] && f["sha256"] == file["sha256"]);
      if (!same)
        throw error(status::input_invalid, "the " + std::string(role) + " file '" + file.value("path", std::string("?")) + "' has changed since '" +
                                               plan.source.path + "' was built (its size or SHA-256 differs): the class tree holds only for the "
                                               "bytes it was built from; build again");
    }
  }
}

tree_cut resolve_cut(const cut_plan& plan, const geom::assembly& built) {
  const auto& source = plan.source;
  const std::string what = "class_tree of '" + source.path + "'";
  const std::size_t n = built.structures.size();
  std::unordered_map<std::int64_t, std::size_t> index_of;
  for (std::size_t i = 0; i < n; ++i) index_of[built.structures[i].id] = i;
  if (source.structures.size() != n)
    throw error(status::input_invalid, "result '" + source.path + "' holds " + std::to_string(source.structures.size()) +
                                           " structures, its inputs give " + std::to_string(n) + " now");
  tree_cut out;
  out.tree.reserve(source.class_tree.size());
  std::int64_t above_parent = 0;
  for (const auto& t : source.class_tree) {
    const auto rep = index_of.find(t.representative);
    if (rep == index_of.end() || built.structures[rep->second].source_fid != t.representative_fid)
      throw error(status::input_invalid, what + ", node " + std::to_string(t.node) + ": its representative (structure " +
                                             std::to_string(t.representative) + ") is not that structure of the inputs");
    out.tree.push_back({t.node, t.parent, rep->second, static_cast<std::size_t>(t.members), t.formed_at_error_m, t.step});
  }
  // The tree's rows are its nodes 1..N in order, and a parent is a later node of it (0 or
  // null: a root), as discover writes it; anything else cannot be cut, and would index
  // outside the tree.
  for (std::size_t i = 0; i < out.tree.size(); ++i) {
    const auto& t = out.tree[i];
    const std::string row = what + ", row " + std::to_string(i + 1);
    if (t.node != static_cast<std::int64_t>(i + 1))
      throw error(status::input_invalid, row + ", field 'node': " + std::to_string(t.node) + " where node " + std::to_string(i + 1) + " was written (the file was changed after urbandict wrote it)");
    if (t.parent < 0 || t.parent > static_cast<std::int64_t>(out.tree.size()) || (t.parent != 0 && t.parent <= t.node))
      throw error(status::input_invalid, row + ", field 'parent': " + std::to_string(t.parent) + " is not a node of the tree (the file was changed after urbandict wrote it)");
  }
  for (const auto& t : out.tree)
    if (t.parent > 0 && static_cast<std::size_t>(t.parent) <= out.tree.size() && t.formed_at_error > out.tree[static_cast<std::size_t>(t.parent) - 1].formed_at_error)
      ++above_parent;
  for (const auto& s : source.steps) out.steps.push_back({s.step, kind_of(s.kind, "steps of '" + source.path + "'"), s.cost, s.queue_key});

  const auto eps_row = source.run.find("metric.eps");
  if (eps_row == source.run.end()) throw error(status::input_invalid, "run table of '" + source.path + "' has no metric.eps row");
  const double from_eps = *io::run_eps(eps_row->second);  // read_result checked it
  const std::vector<double> levels = dictionary::tree_levels(out.tree);
  if (plan.eps) {
    if (*plan.eps > from_eps)
      throw error(status::bad_request, "parameters.eps: " + figure(*plan.eps) + " is above the eps of '" + source.path + "' (" + figure(from_eps) +
                                           "); its class tree holds no merge beyond that: build again at the larger eps");
    out.eps = *plan.eps;
  } else {
    const auto level = dictionary::level_for_words(out.tree, levels, n, static_cast<std::size_t>(*plan.words));
    if (!level) {
      std::size_t roots = 0;
      for (const auto& t : out.tree) roots += t.parent == 0 ? 1 : 0;
      throw error(status::bad_request, "parameters.words: " + std::to_string(*plan.words) + " words cannot be reached: the class tree of '" +
                                           source.path + "' ends with " + std::to_string(roots) + " classes at its eps " + figure(from_eps) +
                                           "; build again at a larger eps");
    }
    out.eps = *level;
  }
  std::int64_t kept = 0;
  for (std::size_t i = n; i < levels.size(); ++i) kept += levels[i] <= out.eps ? 1 : 0;
  out.report = {{"result", source.path}, {"inputs", plan.inputs}, {"from_eps", from_eps}, {"eps", out.eps},
                {"words_target", plan.words ? json(*plan.words) : json(nullptr)}, {"tree_nodes", out.tree.size()},
                {"kept_merges", kept}, {"nodes_above_their_parent", above_parent}};
  return out;
}

}  // namespace urbandict::run
