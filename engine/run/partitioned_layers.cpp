#include "run/detail/partitioned_layers.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>

#include <stdlib.h>

#include "core/error.hpp"
#include "run/detail/dictionary_stages.hpp"
#include "run/steps.hpp"

namespace urbandict::run::detail {

std::pair<std::int64_t, std::int64_t> write_city_history(io::output_dataset& output, const std::vector<partition_record>& partitions,
                                                         std::size_t structures, dictionary::step_record merged, const history_loader& history) {
  io::row_builder tree_builder("class_tree"), step_builder("steps");
  io::layer_appender tree_rows(output, "class_tree"), step_rows(output, "steps");
  // A partition's node as the city numbers it: its leaves are the city's structures by id, its
  // merges follow the merges of the partitions before it.
  const auto node_of = [structures](const partition_record& r, std::int64_t merges_before, std::int64_t node) {
    const auto local = static_cast<std::size_t>(node);
    return local <= r.count ? r.ids[local - 1] : static_cast<std::int64_t>(structures) + merges_before + node - static_cast<std::int64_t>(r.count);
  };
  // The leaves first, in the order of the city's ids (rows 1..N): each one's parent and FID.
  std::vector<std::int64_t> parent(structures, 0), fid(structures, 0);
  std::int64_t merges_before = 0;
  for (std::size_t p = 0; p < partitions.size(); ++p) {
    const partition_record& r = partitions[p];
    const std::vector<dictionary::tree_node> tree = history(p).tree;
    if (tree.size() < r.count) throw error(status::input_invalid, "partition " + std::to_string(p + 1) + "'s class tree has fewer leaves than structures");
    for (std::size_t i = 0; i < r.count; ++i) {
      const auto leaf = static_cast<std::size_t>(r.ids[i] - 1);
      parent[leaf] = tree[i].parent == 0 ? 0 : node_of(r, merges_before, tree[i].parent);
      fid[leaf] = r.source_fids[i];
    }
    merges_before += static_cast<std::int64_t>(tree.size() - r.count);
  }
  for (std::size_t leaf = 0; leaf < structures; ++leaf)
    tree_rows.add(tree_row(tree_builder, {static_cast<std::int64_t>(leaf) + 1, parent[leaf], static_cast<std::int64_t>(leaf) + 1, fid[leaf], 1, 0.0, 0}));
  std::vector<std::int64_t>().swap(parent);
  std::vector<std::int64_t>().swap(fid);
  // Then each partition's merges and steps, partition by partition. A step's words and clusters
  // are the partition's own plus those of the partitions before it as they ended and of those
  // after it as they began.
  merges_before = 0;
  std::int64_t steps_before = 0, words_before = 0, clusters_before = 0, sites_before = 0;
  auto after = static_cast<std::int64_t>(structures);
  for (std::size_t p = 0; p < partitions.size(); ++p) {
    const partition_record& r = partitions[p];
    const partition_history h = history(p);
    for (std::size_t i = r.count; i < h.tree.size(); ++i) {
      const auto& t = h.tree[i];
      tree_rows.add(tree_row(tree_builder, {node_of(r, merges_before, t.node), t.parent == 0 ? 0 : node_of(r, merges_before, t.parent),
                                            r.ids[t.representative], r.source_fids[t.representative], static_cast<std::int64_t>(t.members),
                                            t.formed_at_error, t.step == 0 ? 0 : t.step + steps_before}));
    }
    after -= static_cast<std::int64_t>(r.count);
    for (auto s : h.steps) {
      s.step += steps_before;
      s.words += words_before + after;
      s.clusters += clusters_before + after;
      s.word_sites += sites_before + after;
      step_rows.add(step_row(step_builder, s, structures));
    }
    merges_before += static_cast<std::int64_t>(h.tree.size() - r.count);
    steps_before += static_cast<std::int64_t>(h.steps.size());
    words_before += r.words;
    clusters_before += r.clusters;
    sites_before += r.word_sites;
  }
  merged.step = steps_before + 1;
  step_rows.add(step_row(step_builder, merged, structures));
  return {tree_rows.finish(), step_rows.finish()};
}

nlohmann::json partition_inputs_json(const request::inputs& in, const partition::plan& plan, const geom::assembly& counts, const std::vector<geom::rejected_feature>& rejected) {
  nlohmann::json out = nlohmann::json::object();
  if (plan.parcels) {
    out["parcels"] = vector_input_json(*plan.parcels, counts.parcels_accepted, counts.parcels_repaired, rejected);
    out["parcels"]["features"] = plan.parcel_features;
  }
  if (plan.buildings) {
    nlohmann::json b = vector_input_json(*plan.buildings, counts.buildings_accepted, counts.buildings_repaired, rejected);
    b["features"] = plan.building_features;
    b["on_no_parcel"] = counts.buildings_on_no_parcel;
    if (!in.height_field.empty() || !in.floors_field.empty())
      b["height"] = {{"field", !in.height_field.empty() ? in.height_field : in.floors_field},
                     {"kind", !in.height_field.empty() ? "height" : "floors"},
                     {"with_value", counts.heights_with_value}, {"missing", counts.heights_missing}};
    out["buildings"] = b;
  }
  return out;
}

scratch_folder::scratch_folder() {
  std::string name = (std::filesystem::temp_directory_path() / "urbandict-partitions-XXXXXX").string();
  if (::mkdtemp(name.data()) == nullptr)
    throw error(status::output, "cannot make a folder for the partitions' files in '" + std::filesystem::temp_directory_path().string() + "': " +
                                    std::strerror(errno) + " (give one: work_dir)");
  path = name;
}

scratch_folder::~scratch_folder() {
  std::error_code ignored;
  std::filesystem::remove_all(path, ignored);
}

geom::point plane_centre(const geom::metric_frame& frame, const std::vector<std::pair<double, double>>& centroids) {
  geom::longitude_mean lon;
  double lat = 0;
  std::size_t n = 0;
  for (const auto& [x, y] : centroids) {
    const geom::point p = frame.to_lonlat(x, y);
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) continue;
    lon.add(p.x);
    lat += p.y;
    ++n;
  }
  return {n > 0 ? lon.degrees() : 0.0, n > 0 ? lat / static_cast<double>(n) : 0.0};
}

}  // namespace urbandict::run::detail
