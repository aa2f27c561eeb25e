#include "run/report_run.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>

#include <cpl_string.h>
#include <cpl_vsi.h>
#include <gdal_priv.h>

#include "core/error.hpp"
#include "core/markup.hpp"
#include "dictionary/discover.hpp"
#include "geom/geos.hpp"
#include "geom/metric_frame.hpp"
#include "io/file_output.hpp"
#include "io/fingerprint.hpp"
#include "export/atlas.hpp"
#include "io/raster_source.hpp"
#include "report/html_report.hpp"

namespace urbandict::run {
namespace {

using nlohmann::json;

// The words drawn one by one: the most used first. A city of thousands of words keeps a page
// that opens at once; the map still shows every word.
constexpr std::size_t thumbnails_shown = 60;

// The metrics in reading order; a key not listed follows under its own name.
const std::vector<std::pair<std::string, std::string>>& metric_labels() {
  static const std::vector<std::pair<std::string, std::string>> labels = {
      {"metric.structures", "Structures"},
      {"metric.words", "Words"},
      {"metric.words_per_structure", "Words per structure"},
      {"metric.eps", "Error bound \xCE\xB5"},
      {"metric.units", "Error units"},
      {"metric.norm", "Error norm"},
      {"metric.lambda", "\xCE\xBB (0: fewest words, towards 1: compact word sites)"},
      {"metric.error.mean", "Mean aligned error"},
      {"metric.error.max", "Largest aligned error"},
      {"metric.iou.area_weighted_mean", "Area-weighted IoU of the instances"},
      {"metric.iou.min", "Smallest IoU"},
      {"metric.iou.measured", "Instances with an IoU"},
      {"metric.iou.not_measured", "Instances GEOS could not overlay"},
      {"metric.hausdorff_m.mean", "Mean Hausdorff distance (m)"},
      {"metric.hausdorff_m.max", "Largest Hausdorff distance (m)"},
      {"metric.geometry_bytes.before", "Geometry bytes of the structures"},
      {"metric.geometry_bytes.after", "Geometry bytes of the words and transforms"},
      {"metric.geometry_bytes.ratio", "Geometry kept (after / before)"},
      {"metric.word_sites.count", "Word sites (clusters holding words)"},
      {"metric.word_sites.mean_radius_m", "Mean word-site radius (m)"},
      {"metric.word_sites.clusters", "Clusters"},
  };
  return labels;
}

// The instances pictured in the imagery section, the largest rebuilt from another's word.
constexpr std::size_t pictures_shown = 4;
// Full white in a difference picture: a quarter of the band's data range.
constexpr double difference_full_scale = 0.25;

// An 8-bit image of 1 or 3 bands as a PNG data: URI (GDAL's PNG driver, in memory).
std::string png_uri(int width, int height, const std::vector<std::vector<unsigned char>>& bands) {
  const auto bytes = exporting::png_bytes(width, height, bands, status::internal, "cannot draw a picture of the rebuilt imagery");
  char* text = CPLBase64Encode(static_cast<int>(bytes.size()), bytes.data());
  std::string uri = std::string("data:image/png;base64,") + text;
  CPLFree(text);
  return uri;
}

// One picture's three windows, in 8 bits: the original over the whole window (its own
// footprint's range), the rebuilt inside the footprint, the difference at difference_full_scale.
report::image_picture picture_of(const exporting::instance_picture& p, const std::vector<double>& range) {
  const std::size_t shown = p.original.size() >= 3 ? 3 : 1;
  const std::size_t count = static_cast<std::size_t>(p.width) * static_cast<std::size_t>(p.height);
  std::vector<std::vector<unsigned char>> original(shown, std::vector<unsigned char>(count, 0)), rebuilt = original, difference = original;
  for (std::size_t b = 0; b < shown; ++b) {
    double lo = INFINITY, hi = -INFINITY;
    for (std::size_t k = 0; k < count; ++k)
      if (p.inside[k]) {
        lo = std::min(lo, p.original[b][k]);
        hi = std::max(hi, p.original[b][k]);
      }
    const double span = hi > lo ? hi - lo : 1.0;
    auto byte = [](double v) { return static_cast<unsigned char>(std::lround(std::clamp(v, 0.0, 1.0) * 255.0)); };
    for (std::size_t k = 0; k < count; ++k) {
      original[b][k] = byte((p.original[b][k] - lo) / span);
      if (!p.inside[k]) continue;
      rebuilt[b][k] = byte((p.rebuilt[b][k] - lo) / span);
      difference[b][k] = byte(std::abs(p.original[b][k] - p.rebuilt[b][k]) / (difference_full_scale * range[b]));
    }
  }
  char caption[200];
  std::snprintf(caption, sizeof caption, "structure %lld from word %lld (structure %lld): PSNR %.1f dB, SSIM %.3f", static_cast<long long>(p.structure_id),
                static_cast<long long>(p.word_id), static_cast<long long>(p.word_structure_id), p.psnr_db.value_or(NAN), p.ssim.value_or(NAN));
  return {caption, png_uri(p.width, p.height, original), png_uri(p.width, p.height, rebuilt), png_uri(p.width, p.height, difference), p.width, p.height};
}

// The orthophoto rebuilt from the words (export/atlas.hpp): figures and pictures for the page,
// and the same figures for the JSON report. Working files go in a directory beside the page.
report::image_section image_section_of(const io::result_dataset& r, const std::string& raster_path, const std::string& html_path, json& figures,
                                       const progress& progress) {
  const io::raster_source raster(raster_path);
  const exporting::word_atlas atlas = exporting::make_atlas(r, raster, progress.sub(0.0, 0.4));
  const std::string scratch = io::partial_path(html_path, ".d");
  std::error_code ec;
  std::filesystem::create_directory(scratch, ec);
  if (ec) throw error(status::output, "cannot make the working directory '" + scratch + "': " + ec.message());
  struct removed {
    std::string dir;
    ~removed() {
      std::error_code e;
      std::filesystem::remove_all(dir, e);
    }
  } cleanup{scratch};
  exporting::rebuild_options o;
  o.scratch_dir = scratch;
  o.pictures = pictures_shown;
  const exporting::rebuild_figures rebuilt = exporting::rebuild_ortho(r, atlas, raster, o, progress.sub(0.4, 0.9));
  const std::int64_t atlas_bytes = exporting::atlas_bytes(atlas, scratch, o.compression);
  const auto psnr = exporting::psnr_db(rebuilt.overall);
  const auto ssim = exporting::mean_ssim(rebuilt.overall);
  const double share = rebuilt.footprint_bytes > 0 ? static_cast<double>(atlas_bytes) / static_cast<double>(rebuilt.footprint_bytes) : NAN;
  auto text = [](const char* format, double v) {
    char t[64];
    std::snprintf(t, sizeof t, format, v);
    return std::string(t);
  };
  report::image_section image;
  image.figures = {{"Orthophoto", raster_path},
                   {"Words' patches (one each)", std::to_string(atlas.patches.size())},
                   {"Ground size of a pixel", text("%.3f m", atlas.pixel_m)},
                   {"Footprint pixels rebuilt", std::to_string(rebuilt.pixels)},
                   {"PSNR over the footprints", psnr ? text("%.1f dB", *psnr) : "none"},
                   {"SSIM over the footprints (1 = the same)", ssim ? text("%.3f", *ssim) : "none"},
                   {"Bytes of the words' patches (the atlas)", std::to_string(atlas_bytes)},
                   {"Bytes of the original over the footprints", std::to_string(rebuilt.footprint_bytes)},
                   {"Imagery kept (atlas / original)", std::isfinite(share) ? text("%.1f %%", 100 * share) : "none"}};
  image.difference_scale = "white: a difference of a quarter of the image's range of values";
  for (const auto& p : rebuilt.pictures) image.pictures.push_back(picture_of(p, rebuilt.data_range));
  figures = {{"raster", raster_path},
             {"psnr_db", psnr ? json(*psnr) : json(nullptr)},
             {"ssim", ssim ? json(*ssim) : json(nullptr)},
             {"atlas_bytes", atlas_bytes},
             {"original_over_footprints", rebuilt.footprint_bytes},
             {"pictures", image.pictures.size()}};
  return image;
}

std::string run_value(const io::result_dataset& r, const std::string& key) {
  const auto found = r.run.find(key);
  return found == r.run.end() ? std::string() : found->second;
}

// Shapes of the result in the metres of one azimuthal-equidistant frame.
class metre_layout {
public:
  metre_layout(const geom::geos_context& geos, const geom::metric_frame& frame) : m_geos(geos), m_frame(frame) {}

  geom::local_shape shape(const io::wkb_bytes& wkb, const geom::point& centre_lonlat) const {
    if (wkb.empty()) return {};
    const auto g = geom::from_wkb(m_geos, wkb.data(), wkb.size());
    std::vector<geom::lonlat_ring> rings;
    if (!g || !m_frame.rings_lonlat(m_geos, g.get(), rings)) return {};
    return geom::to_local(m_frame, rings, centre_lonlat.x, centre_lonlat.y);
  }

  // The longitude/latitude of the middle of the geometries' extent (layer CRS); NaN if none.
  geom::point centre(const std::vector<const io::wkb_bytes*>& geometries) const {
    double min_x = std::numeric_limits<double>::infinity(), min_y = min_x, max_x = -min_x, max_y = -min_x;
    for (const auto* wkb : geometries) {
      if (wkb->empty()) continue;
      const auto g = geom::from_wkb(m_geos, wkb->data(), wkb->size());
      if (!g) continue;
      double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
      if (GEOSGeom_getExtent_r(m_geos.handle(), g.get(), &x0, &y0, &x1, &y1) == 0) continue;
      min_x = std::min(min_x, x0), min_y = std::min(min_y, y0), max_x = std::max(max_x, x1), max_y = std::max(max_y, y1);
    }
    if (!(max_x >= min_x)) return {NAN, NAN};
    return m_frame.to_lonlat((min_x + max_x) / 2, (min_y + max_y) / 2);
  }

private:
  const geom::geos_context& m_geos;
  const geom::metric_frame& m_frame;
};

std::vector<std::pair<std::string, std::string>> facts_of(const io::result_dataset& r) {
  std::vector<std::pair<std::string, std::string>> facts;
  auto add = [&](const std::string& label, const std::string& text) {
    if (!text.empty()) facts.emplace_back(label, text);
  };
  add("Result", r.path);
  add("Written by", "urbandict " + run_value(r, "version.urbandict") + " " + r.request.value("algorithm", std::string()));
  for (const auto& [role, label] : std::vector<std::pair<std::string, std::string>>{{"parcels", "Parcels"}, {"buildings", "Buildings"}, {"raster", "Raster"}}) {
    const std::string path = run_value(r, "input." + role + ".path"), layer = run_value(r, "input." + role + ".layer");
    add(label, path.empty() ? "" : path + (layer.empty() ? "" : " (layer " + layer + ")"));
  }
  add("Structures", run_value(r, "count.structures"));
  add("Rejected features", run_value(r, "count.rejected"));
  const json& p = r.build_parameters;
  std::string parameters;
  for (const char* name : {"eps", "error_units", "error_norm", "lambda", "mirror", "k", "cluster_radius_max_m", "adjacency_gap_m", "min_iou", "local_search"})
    if (p.contains(name)) parameters += (parameters.empty() ? "" : ", ") + std::string(name) + " " + (p[name].is_string() ? p[name].get<std::string>() : p[name].dump());
  add("Parameters", parameters);
  add("Libraries", "GDAL " + run_value(r, "version.gdal") + ", GEOS " + run_value(r, "version.geos") + ", PROJ " + run_value(r, "version.proj"));
  return facts;
}

}  // namespace

json write_html_report(const io::result_dataset& r, const std::string& html_path, io::publication& out, const progress& progress,
                       const std::string& raster) {
  progress.report(0.0, "report");
  geom::proj_context proj;
  geom::geos_context geos;
  const geom::metric_frame frame(proj, r.crs_wkt, "result '" + r.path + "'");
  const metre_layout layout(geos, frame);

  report::content c;
  c.title = std::filesystem::path(r.path).filename().string();
  c.facts = facts_of(r);
  for (const auto& [key, label] : metric_labels())
    if (r.run.count(key)) c.metrics.push_back({key, label, r.run.at(key)});
  for (const auto& entry : r.run) {
    const std::string& key = entry.first;  // a named reference: clang 14 cannot capture a structured binding
    const bool listed = std::any_of(metric_labels().begin(), metric_labels().end(), [&](const auto& l) { return l.first == key; });
    if (key.rfind("metric.", 0) == 0 && !listed) c.metrics.push_back({key, key.substr(7), entry.second});
  }
  c.error_unit = run_value(r, "metric.units") == "relative" ? "" : "m";
  c.eps = r.build_parameters.value("eps", 0.0);
  c.structures = static_cast<std::int64_t>(r.structures.size());
  c.words = static_cast<std::int64_t>(r.words.size());
  for (const auto& s : r.steps)
    c.steps.push_back({s.step, s.kind, s.cost, s.words, s.word_sites, s.mean_site_radius_m, s.instancing_benefit, s.clustering_benefit});
  // The words a cut of the class tree keeps at each level (dictionary::tree_levels): every
  // merge node at or below the level is one class less.
  std::vector<dictionary::tree_node> tree;
  tree.reserve(r.class_tree.size());
  for (const auto& t : r.class_tree) tree.push_back({t.node, t.parent, 0, static_cast<std::size_t>(t.members), t.formed_at_error_m, t.step});
  const std::vector<double> levels = dictionary::tree_levels(tree);
  std::vector<double> merge_levels;
  for (std::size_t i = r.structures.size(); i < levels.size(); ++i) merge_levels.push_back(levels[i]);
  std::sort(merge_levels.begin(), merge_levels.end());
  for (std::size_t k = 0; k < merge_levels.size(); ++k)
    c.words_at_level.push_back({merge_levels[k], static_cast<double>(r.structures.size() - k - 1)});
  progress.report(0.1, "report: map");

  std::vector<const io::wkb_bytes*> mapped;
  for (const auto& s : r.clusters) mapped.push_back(&s.geometry);
  for (const auto& w : r.words) mapped.push_back(&w.geometry);
  const geom::point centre = layout.centre(mapped);
  if (std::isfinite(centre.x)) {
    for (const auto& s : r.clusters) c.sites.push_back({s.cluster_id, layout.shape(s.geometry, centre)});
    for (const auto& w : r.words) c.word_places.push_back({w.word_id, layout.shape(w.geometry, centre)});
  }
  progress.report(0.5, "report: words");

  // The words by use; each drawn about its own centroid, with the buildings it carries (its
  // own instance's buildings: the word laid onto itself).
  std::vector<const io::result_word*> by_use;
  for (const auto& w : r.words) by_use.push_back(&w);
  std::stable_sort(by_use.begin(), by_use.end(), [](const auto* a, const auto* b) { return a->member_count > b->member_count; });
  if (by_use.size() > thumbnails_shown) by_use.resize(thumbnails_shown);
  std::map<std::int64_t, std::vector<const io::wkb_bytes*>> buildings_on;
  for (const auto& b : r.instance_buildings) buildings_on[b.structure_id].push_back(&b.geometry);
  for (const auto* w : by_use) {
    progress.check();
    const geom::point own_centre = layout.centre({&w->geometry});
    if (!std::isfinite(own_centre.x)) continue;
    report::word_sketch sketch{w->word_id, w->member_count, w->max_error_m, w->mean_error_m, w->area_m2, layout.shape(w->geometry, own_centre), {}};
    for (const auto* b : buildings_on[w->structure_id]) sketch.buildings.push_back(layout.shape(*b, own_centre));
    c.thumbnails.push_back(std::move(sketch));
  }
  json image_figures;
  if (!raster.empty()) c.image = image_section_of(r, raster, html_path, image_figures, progress.sub(0.6, 0.95));
  const std::string page = report::html(c);
  progress.report(0.95, "report: writing");
  out.add_bytes(html_path, page);
  json section = {{"path", html_path},
          {"bytes", page.size()},
          {"structures", c.structures},
          {"words", c.words},
          {"word_sites", c.sites.size()},
          {"thumbnails", c.thumbnails.size()},
          {"steps", c.steps.size()},
          {"metrics", c.metrics.size()}};
  if (!raster.empty()) section["image"] = image_figures;
  return section;
}

json write_synthesis_html(const json& s, const std::string& output_path, const std::string& html_path, io::publication& out) {
  auto e = [](const std::string& text) { return markup_escaped(text); };
  // Figures as a planner reads them: whole numbers as they are, measures to 3 decimals.
  auto number = [](const json& v) {
    if (!v.is_number_float()) return v.is_string() ? v.get<std::string>() : v.dump();
    char text[32];
    std::snprintf(text, sizeof text, "%.3f", v.get<double>());
    return std::string(text);
  };
  const std::string unit = s.value("units", "metres") == "metres" ? " m" : " (relative)";
  std::string rows;
  auto row = [&](const std::string& label, const std::string& value) { rows += "<tr><th>" + e(label) + "</th><td>" + e(value) + "</td></tr>\n"; };
  row("Dictionary", s.value("result", ""));
  row("Words in the dictionary", number(s["words"]));
  row("Parcels", number(s["parcels"]));
  row("Parcels given a word", number(s["fitted"]));
  row("Parcels no word fits", number(s["unfitted"]));
  for (const auto& [reason, count] : s["unfitted_by_reason"].items()) row("  of which " + reason, number(count));
  row("Different words used", number(s["words_used"]));
  row("Buildings placed", number(s["buildings"]));
  row("Error bound (eps)", number(s["eps"]) + unit);
  row("Mean error of a fitted parcel", number(s["error"]["mean"]) + unit);
  row("Largest error", number(s["error"]["max"]) + unit);
  row("Overlap of word and parcel (area-weighted IoU)", number(s["iou"]["area_weighted_mean"]));
  row("Setback of buildings from the parcel edge", number(s["setback_m"]) + " m");
  const std::string title = std::filesystem::path(output_path).filename().string();
  const std::string page = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + e(title) +
                           "</title>\n<style>body{font-family:sans-serif;margin:2em;max-width:50em}th{text-align:left;font-weight:normal;"
                           "padding-right:2em}td{font-weight:bold}</style></head>\n<body><h1>Synthesis: " + e(title) +
                           "</h1>\n<p>Each parcel was given the dictionary's word that fits it best within the error bound, its buildings kept "
                           "inside the parcel and away from its edge; parcels no word fits are listed in the layer <code>unfitted</code> with the "
                           "reason.</p>\n<table>\n" + rows + "</table>\n</body></html>\n";
  out.add_bytes(html_path, page);
  return {{"path", html_path}, {"bytes", page.size()}};
}

json report_algorithm(const algorithms::report_params& p, const progress& progress) {
  const std::string& result_path = p.result;
  const std::string& html_path = p.report_html;
  io::input_files inputs;
  inputs.add_dataset(result_path);
  const std::string raster = p.raster.value_or(std::string());
  if (!raster.empty()) inputs.add_dataset(raster);
  io::check_file_target(html_path, p.overwrite, inputs);
  const io::result_dataset r = io::read_result(result_path);
  progress.report(0.3, "result read");
  json by_reason = json::object();
  for (const auto& [key, value] : r.run)
    if (key.rfind("count.rejected.", 0) == 0) by_reason[key.substr(15)] = *io::run_count(value);  // read_result checked the counts
  const std::string rejected = run_value(r, "count.rejected");
  const auto file = io::fingerprint_file(result_path);
  json report = {{"algorithm", "report"},
                 {"inputs", {{"result", {{"path", result_path}, {"files", json::array({{{"path", file.path}, {"bytes", file.bytes}, {"sha256", file.sha256}}})}}}}},
                 {"structures", {{"count", r.structures.size()}}},
                 {"rejected", {{"count", rejected.empty() ? 0 : *io::run_count(rejected)}, {"by_reason", by_reason}}}};
  io::publication out(inputs, p.overwrite);
  report["report"] = write_html_report(r, html_path, out, progress.sub(0.3, 1.0), raster);
  out.publish();
  return report;
}

}  // namespace urbandict::run
