// The rows of a result's layers other than the instances: the words at their real places, the
// word sites and the order to survey them, the class tree and the queue's steps; and the
// related tables that tie them together.
#include <cmath>
#include <string>

#include "dictionary/acquisition.hpp"
#include "run/detail/dictionary_stages.hpp"
#include "run/rows.hpp"

namespace urbandict::run::detail {
namespace {

const char* kind_name(dictionary::step_kind k) {
  switch (k) {
    case dictionary::step_kind::merge: return "merge";
    case dictionary::step_kind::join: return "join";
    case dictionary::step_kind::retire: return "retire";
  }
  return "merge";
}

}  // namespace

std::vector<io::output_row> structure_rows(const geom::geos_context& geos, const std::vector<geom::structure>& structures, std::size_t first) {
  std::vector<io::output_row> rows;
  rows.reserve(structures.size() - first);
  io::row_builder row("structures");
  for (std::size_t i = first; i < structures.size(); ++i) {
    const geom::structure& s = structures[i];
    rows.push_back(row.set("structure_id", s.id)
                       .set("source", s.source)
                       .set("source_fid", s.source_fid)
                       .set("parcel_fids", joined(s.parcel_fids))
                       .set("building_fids", joined(s.building_fids))
                       .set("building_count", static_cast<std::int64_t>(s.building_fids.size()))
                       .set("area_m2", s.area_m2)
                       .set("perimeter_m", s.perimeter_m)
                       .set("building_area_m2", s.building_area_m2)
                       .set("height_m", optional_field(s.height_m))
                       .set("max_height_m", optional_field(s.max_height_m))
                       .set("scale_factor", optional_field(s.scale_factor))
                       .take(geom::geometry_wkb(geos, s)));
  }
  return rows;
}

std::vector<io::output_row> word_rows(const geom::assembly& built, const geom::geos_context& geos, const dictionary::discovery& d) {
  const auto& structures = built.structures;
  std::vector<io::output_row> rows;
  io::row_builder word_row("dictionary");
  for (std::size_t w = 0; w < d.words.size(); ++w) {
    const auto& word = d.words[w];
    const auto& st = structures[word.representative];
    rows.push_back(word_row.set("word_id", static_cast<std::int64_t>(w) + 1)
                       .set("structure_id", st.id)
                       .set("source_fid", st.source_fid)
                       .set("parcel_fids", joined(st.parcel_fids))
                       .set("member_count", static_cast<std::int64_t>(word.members.size()))
                       .set("max_error_m", word.max_error)
                       .set("mean_error_m", word.mean_error)
                       .set("area_m2", st.area_m2)
                       .set("building_count", static_cast<std::int64_t>(st.building_fids.size()))
                       .set("height_m", optional_field(st.height_m))
                       .set("cluster_id", word.cluster)
                       .take(geom::geometry_wkb(geos, st)));
  }
  return rows;
}

// Word sites: the clusters that hold words, as the convex hull of their structures.
std::vector<io::output_row> cluster_rows(const geom::assembly& built, const geom::geos_context& geos, const dictionary::discovery& d) {
  const auto& structures = built.structures;
  std::vector<io::output_row> rows;
  io::row_builder cluster_row("clusters");
  for (const auto& site : d.sites) {
    std::vector<GEOSGeometry*> parts;
    for (const std::size_t s : site.structures) parts.push_back(geom::geometry_copy(geos, structures[s]).release());
    std::string ids;
    for (const std::size_t w : site.words) ids += (ids.empty() ? "" : ",") + std::to_string(w + 1);
    rows.push_back(cluster_row.set("cluster_id", site.id)
                       .set("word_count", static_cast<std::int64_t>(site.words.size()))
                       .set("structure_count", static_cast<std::int64_t>(site.structures.size()))
                       .set("structures_served", static_cast<std::int64_t>(site.served))
                       .set("radius_m", site.radius_m)
                       .set("word_ids", ids)
                       .take(geom::convex_hull_wkb(geos, std::move(parts))));
  }
  return rows;
}

// The word sites again, in the order to survey them; each with its site's hull.
std::vector<io::output_row> acquisition_rows(const dictionary::discovery& d, std::size_t structures, const std::vector<io::output_row>& clusters) {
  std::vector<io::output_row> rows;
  io::row_builder acquisition_row("acquisition_sites");
  for (const auto& a : dictionary::rank_acquisition_sites(d.sites, structures)) {
    const auto& site = d.sites[a.site];
    rows.push_back(acquisition_row.set("rank", a.rank)
                       .set("cluster_id", site.id)
                       .set("word_count", static_cast<std::int64_t>(site.words.size()))
                       .set("structures_served", static_cast<std::int64_t>(site.served))
                       .set("radius_m", site.radius_m)
                       .set("served_per_m", std::isnan(a.served_per_m) ? io::field_value(std::monostate{}) : io::field_value(a.served_per_m))
                       .set("cumulative_served", static_cast<std::int64_t>(a.cumulative_served))
                       .set("cumulative_share", a.cumulative_share)
                       .take(clusters[a.site].wkb));
  }
  return rows;
}

std::int64_t write_class_tree(const geom::assembly& built, const dictionary::discovery& d, io::output_dataset& output) {
  const auto& structures = built.structures;
  io::layer_appender rows(output, "class_tree");
  io::row_builder builder("class_tree");
  for (const auto& t : d.tree)
    rows.add(tree_row(builder, {t.node, t.parent, structures[t.representative].id, structures[t.representative].source_fid,
                                static_cast<std::int64_t>(t.members), t.formed_at_error, t.step}));
  return rows.finish();
}

io::output_row tree_row(io::row_builder& builder, const tree_row_values& v) {
  return builder.set("node", v.node)
      .set("parent", v.parent == 0 ? io::field_value(std::monostate{}) : io::field_value(v.parent))
      .set("representative", v.representative)
      .set("representative_fid", v.representative_fid)
      .set("members", v.members)
      .set("formed_at_error_m", v.formed_at_error_m)
      .set("step", v.step)
      .take();
}

io::output_row step_row(io::row_builder& step_builder, const dictionary::step_record& s, std::size_t n) {
  return step_builder.set("step", s.step)
      .set("kind", std::string(kind_name(s.kind)))
      .set("cost", s.cost)
      .set("queue_key", s.key)
      .set("words", s.words)
      .set("clusters", s.clusters)
      .set("word_sites", s.word_sites)
      .set("mean_site_radius_m", s.mean_site_radius_m)
      .set("instancing_benefit", s.words > 0 ? static_cast<double>(n) / static_cast<double>(s.words) : 0.0)
      .set("clustering_benefit", s.word_sites > 0 ? static_cast<double>(n) / static_cast<double>(s.word_sites) : 0.0)
      .take();
}

std::int64_t write_steps(const dictionary::discovery& d, std::size_t n, io::output_dataset& output) {
  io::layer_appender rows(output, "steps");
  io::row_builder builder("steps");
  for (const auto& s : d.steps) rows.add(step_row(builder, s, n));
  return rows.finish();
}

void add_relations(const dictionary::discovery& d, io::output_dataset& output) {
  std::vector<std::pair<std::int64_t, std::int64_t>> instance_word, word_site;
  for (std::size_t s = 0; s < d.instances.size(); ++s) instance_word.emplace_back(static_cast<std::int64_t>(s) + 1, static_cast<std::int64_t>(d.instances[s].word) + 1);
  std::vector<std::int64_t> site_fid(d.sites.empty() ? 1 : static_cast<std::size_t>(d.sites.back().id) + 1, 0);
  for (std::size_t i = 0; i < d.sites.size(); ++i) site_fid[static_cast<std::size_t>(d.sites[i].id)] = static_cast<std::int64_t>(i) + 1;
  for (std::size_t w = 0; w < d.words.size(); ++w)
    word_site.emplace_back(static_cast<std::int64_t>(w) + 1, site_fid[static_cast<std::size_t>(d.words[w].cluster)]);
  output.add_relation({"instances", "dictionary", "instance_word", std::move(instance_word)});
  output.add_relation({"dictionary", "clusters", "word_site", std::move(word_site)});
}

}  // namespace urbandict::run::detail
