#include "run/synthesize_run.hpp"

#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>

#include "core/log.hpp"
#include "core/error.hpp"
#include "reconstruct/placement.hpp"
#include "run/rows.hpp"
#include "run/similarity_run.hpp"
#include "synthesize/synthesize.hpp"

namespace urbandict::run {
namespace {

using nlohmann::json;

// ---- the words

std::string word_what(const std::string& path, std::int64_t word_id) { return "result '" + path + "': word " + std::to_string(word_id); }

// A word as synthesis uses it: its structure as built (for its signature) and its buildings as
// the parts on its own parcel, which is what it can promise to keep on a parcel of its shape.
// Its buildings are the instance_buildings of its own structure, which must be the word's own
// instance, laid at rotation 0.
synthesize::word word_from(const io::result_word& w, const io::result_instance* own, const std::vector<const io::result_instance_building*>& on_it,
                           const geom::geos_context& geos, const geom::metric_frame& frame, const std::string& path) {
  const std::string what = word_what(path, w.word_id);
  if (own == nullptr || own->word_id != w.word_id || own->rotation_deg != 0 || own->mirrored)
    throw error(status::input_invalid, what + ": its structure " + std::to_string(w.structure_id) +
                                           " is not its own instance at rotation 0, so its buildings cannot be read from instance_buildings");
  auto geometry = geom::from_wkb(geos, w.geometry.data(), w.geometry.size());
  if (!geometry) throw error(status::input_invalid, what + " has no readable geometry");
  std::vector<geom::geometry_ptr> buildings, clipped;
  std::vector<std::int64_t> building_fids;
  synthesize::word out;
  out.word_id = w.word_id;
  out.height_m = w.height_m;
  for (const io::result_instance_building* b : on_it) {
    const std::string building = what + ": building " + std::to_string(b->word_building_fid);
    if (b->word_id != w.word_id) throw error(status::input_invalid, building + " of its structure belongs to word " + std::to_string(b->word_id));
    if (b->height_m.has_value() != w.height_m.has_value() || (b->height_m && std::abs(*b->height_m - *w.height_m) > 1e-9))
      throw error(status::input_invalid, building + " has a height other than its word's");
    auto g = geom::from_wkb(geos, b->geometry.data(), b->geometry.size());
    if (!g) throw error(status::input_invalid, building + " has no readable geometry");
    auto part = geom::own(geos, GEOSIntersection_r(geos.handle(), g.get(), geometry.get()));
    double area = 0;
    if (part && GEOSArea_r(geos.handle(), part.get(), &area) == 1 && area > 0) {
      clipped.push_back(std::move(part));
      out.building_fids.push_back(b->word_building_fid);
    }
    buildings.push_back(std::move(g));
    building_fids.push_back(b->word_building_fid);
  }
  auto as_list = [](const std::vector<geom::geometry_ptr>& list) {
    std::vector<const GEOSGeometry*> raw;
    for (const auto& g : list) raw.push_back(g.get());
    return raw;
  };
  auto footprints = geom::structure_from(geos, frame, geom::own(geos, GEOSGeom_clone_r(geos.handle(), geometry.get())), as_list(clipped));
  auto built = geom::structure_from(geos, frame, std::move(geometry), as_list(buildings));
  if (!built || !footprints) throw error(status::input_invalid, what + ": PROJ cannot place it on the Earth");
  built->id = w.structure_id;
  built->height_m = w.height_m;
  built->building_fids = std::move(building_fids);
  out.structure = std::move(*built);
  out.footprints = std::move(footprints->building_shapes);
  return out;
}

const char* reason_code(synthesize::outcome o) { return o == synthesize::outcome::no_room ? "no_room" : "no_word_within_eps"; }

std::string figure(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3f", v);
  return text;
}

std::string unfitted_detail(const synthesize::choice& c, double eps, double setback_m, const std::string& unit) {
  if (c.result == synthesize::outcome::no_word_within_eps)
    return "no word is within eps = " + figure(eps) + unit + (c.word ? " (the best is " + figure(c.alignment.distance) + unit + ")" : "");
  std::string detail = std::to_string(c.words_within_eps) + " word(s) within eps = " + figure(eps) + unit + ", none fits: ";
  if (c.left_parcel > 0)
    detail += std::to_string(c.left_parcel) + " would put a building " +
              (setback_m > 0 ? "outside the parcel or closer than " + figure(setback_m) + " m to its boundary" : "outside the parcel");
  if (c.below_min_iou > 0) detail += std::string(c.left_parcel > 0 ? ", " : "") + std::to_string(c.below_min_iou) + " overlap it below min_iou";
  return detail;
}

}  // namespace

style read_style(const algorithms::synthesize_params& parameters) {
  style out;
  out.result = io::read_result(parameters.result);
  const std::string& path = out.result.path;
  const json& build_parameters = out.result.build_parameters;
  // The three a synthesis cannot do without, checked by name: a file changed after urbandict
  // wrote it may lack any of them.
  for (const char* needed : {"eps", "angles", "oversample"}) {
    if (!build_parameters.contains(needed))
      throw error(status::input_invalid, "result '" + path + "': the request it was built with has no " + std::string(needed));
    const json& v = build_parameters[needed];
    if (!v.is_number() || (std::string(needed) != "eps" && !v.is_number_integer()))
      throw error(status::input_invalid, "result '" + path + "', table 'run', row 'request', field 'value': parameters." + needed + " is " + v.dump() +
                                             ", not a number (the file was changed after urbandict wrote it)");
  }
  try {
    out.built_with = build_parameters.get<algorithms::build_params>();
  } catch (const std::exception& e) {
    throw error(status::input_invalid, "result '" + path + "', table 'run', row 'request': the parameters it was built with do not read as a build's (" +
                                           e.what() + "; the file was changed after urbandict wrote it)");
  }
  // The dictionary's own eps (a cut's is below its build's), unless the request gives one.
  const auto metric = out.result.run.find("metric.eps");
  out.eps = parameters.eps                     ? *parameters.eps
            : metric != out.result.run.end()   ? *io::run_eps(metric->second)  // read_result checked it
                                               : out.built_with.eps.front();
  if (out.result.words.empty()) throw error(status::input_invalid, "result '" + path + "' holds no words");
  return out;
}

json synthesize_city(const algorithms::synthesize_params& parameters, const style& source, const geom::assembly& built, const geom::geos_context& geos,
                     const geom::proj_context& proj, const geom::metric_frame& frame, io::output_dataset& output, json& layers,
                     json& warnings, const progress& progress) {
  const io::result_dataset& result = source.result;
  const algorithms::build_params& built_with = source.built_with;
  const std::string& path = result.path;
  const geom::metric_frame result_frame(proj, result.crs_wkt, "result '" + path + "'");
  std::map<std::int64_t, const io::result_instance*> instance_of;
  for (const auto& i : result.instances) instance_of[i.structure_id] = &i;
  std::map<std::int64_t, std::vector<const io::result_instance_building*>> buildings_of;
  for (const auto& b : result.instance_buildings) buildings_of[b.structure_id].push_back(&b);
  std::vector<synthesize::word> words;
  words.reserve(result.words.size());
  for (const auto& w : result.words) {
    const auto own = instance_of.find(w.structure_id);
    words.push_back(word_from(w, own != instance_of.end() ? own->second : nullptr, buildings_of[w.structure_id], geos, result_frame, path));
    progress.check();
  }
  progress.report(0.1, "read the dictionary");

  // The channels the new parcels can be compared on: without buildings they have no building
  // radii and no heights, and against a word's they would only measure the word's buildings.
  bool with_buildings = false;
  for (const auto& s : built.structures) with_buildings = with_buildings || !s.building_fids.empty();
  synthesize::options o;
  o.compare = compare_options_from(built_with);
  o.compare.mirror = parameters.mirror;
  if (o.compare.image_weight > 0 && built_with.raster)
    log::warn(warnings, "the result was built with an image term (a raster); synthesis has none, so the term is left out");
  o.compare.image_weight = 0;
  if (!with_buildings) {
    o.compare.building_weight = 0;
    o.compare.height_weight = 0;
  }
  o.angles = built_with.angles;
  o.oversample = built_with.oversample;
  o.eps = source.eps;
  o.setback_m = parameters.setback_m;
  o.min_iou = built_with.min_iou;
  o.layer_turn = geom::layer_axis_turns(frame, built.structures, progress);
  const auto choices = synthesize::synthesize(words, built.structures, o, progress.sub(0.1, 0.85));

  const std::string unit = o.compare.units == similarity::error_units::relative ? "" : " m";
  std::vector<io::output_row> parcel_rows, building_rows, unfitted_rows;
  io::row_builder parcel_row("synthetic_parcels"), building_row("synthetic_buildings"), unfitted_row("unfitted");
  json by_reason = json::object();
  double error_sum = 0, error_max = 0, area_sum = 0, iou_area_sum = 0;
  std::set<std::size_t> words_used;
  for (std::size_t i = 0; i < choices.size(); ++i) {
    progress.check();
    const auto& s = built.structures[i];
    const auto& c = choices[i];
    auto wkb = geom::to_wkb(geos, s.geometry.get());
    if (c.result != synthesize::outcome::fitted) {
      by_reason[reason_code(c.result)] = by_reason.value(reason_code(c.result), 0) + 1;
      unfitted_rows.push_back(unfitted_row.set("parcel_fid", s.source_fid)
                                  .set("parcel_fids", joined(s.parcel_fids))
                                  .set("reason", std::string(reason_code(c.result)))
                                  .set("detail", unfitted_detail(c, o.eps, o.setback_m, unit))
                                  .set("best_error_m", c.word ? io::field_value(c.alignment.distance) : io::field_value(std::monostate{}))
                                  .set("best_word_id", c.word ? io::field_value(words[*c.word].word_id) : io::field_value(std::monostate{}))
                                  .set("words_within_eps", static_cast<std::int64_t>(c.words_within_eps))
                                  .set("area_m2", s.area_m2)
                                  .take(std::move(wkb)));
      continue;
    }
    const auto& w = words[*c.word];
    words_used.insert(*c.word);
    error_sum += c.alignment.distance;
    error_max = std::max(error_max, c.alignment.distance);
    if (c.iou) {
      area_sum += s.area_m2;
      iou_area_sum += *c.iou * s.area_m2;
    }
    std::int64_t placed = 0;
    for (std::size_t b = 0; b < c.buildings.size(); ++b) {
      auto bw = reconstruct::layer_wkb(geos, frame, c.buildings[b], s.origin_lonlat);
      if (bw.empty())
        throw error(status::input_invalid, "parcel " + std::to_string(s.source_fid) + ": PROJ could not take a placed building back into the layer's CRS (placed beyond where it is defined)");
      building_rows.push_back(building_row.set("parcel_fid", s.source_fid)
                                  .set("word_id", w.word_id)
                                  .set("word_building_fid", w.building_fids[b])
                                  .set("height_m", optional_field(w.height_m))
                                  .take(std::move(bw)));
      ++placed;
    }
    parcel_rows.push_back(parcel_row.set("parcel_fid", s.source_fid)
                              .set("parcel_fids", joined(s.parcel_fids))
                              .set("word_id", w.word_id)
                              .set("rotation_deg", c.alignment.rotation_deg)
                              .set("mirrored", static_cast<std::int64_t>(c.alignment.mirrored ? 1 : 0))
                              .set("error_m", c.alignment.distance)
                              .set("parcel_error_m", c.alignment.parcel_term)
                              .set("building_error_m", c.alignment.building_term)
                              .set("iou", optional_field(c.iou))
                              .set("building_count", placed)
                              .set("words_tried", static_cast<std::int64_t>(c.words_tried))
                              .set("area_m2", s.area_m2)
                              .take(std::move(wkb)));
  }
  progress.report(0.9, "writing");
  layers.push_back({{"name", "synthetic_parcels"}, {"features", output.write_layer("synthetic_parcels", parcel_rows)}});
  layers.push_back({{"name", "synthetic_buildings"}, {"features", output.write_layer("synthetic_buildings", building_rows)}});
  layers.push_back({{"name", "unfitted"}, {"features", output.write_layer("unfitted", unfitted_rows)}});

  const auto fitted = static_cast<double>(parcel_rows.size());
  return {{"result", path},
          {"words", words.size()},
          {"parcels", choices.size()},
          {"fitted", parcel_rows.size()},
          {"unfitted", unfitted_rows.size()},
          {"unfitted_by_reason", by_reason},
          {"buildings", building_rows.size()},
          {"words_used", words_used.size()},
          {"eps", o.eps},
          {"setback_m", o.setback_m},
          {"mirror", o.compare.mirror},
          {"min_iou", o.min_iou},
          {"units", o.compare.units == similarity::error_units::relative ? "relative" : "metres"},
          {"norm", o.compare.norm == similarity::error_norm::max ? "max" : "rms"},
          {"weights", {{"parcel", o.compare.parcel_weight}, {"building", o.compare.building_weight}, {"height", o.compare.height_weight}}},
          {"error", {{"mean", fitted > 0 ? error_sum / fitted : 0.0}, {"max", error_max}}},
          {"iou", {{"area_weighted_mean", area_sum > 0 ? iou_area_sum / area_sum : 0.0}}}};
}

}  // namespace urbandict::run
