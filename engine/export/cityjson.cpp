#include "export/cityjson.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace urbandict::exporting {
namespace {

using nlohmann::json;

// Rounded so the same model writes the same text (and no "-0").
double tidy(double v, double unit) {
  const double r = std::round(v / unit) * unit;
  return r == 0 ? 0.0 : r;
}

// A word's buildings as one MultiSolid: per building a closed shell of a roof, a floor and a
// wall per edge, every surface oriented counter-clockwise seen from outside.
json template_of(const word_template& word, json& vertices) {
  json solids = json::array();
  for (const auto& building : word.buildings) {
    json shell = json::array();
    std::vector<std::vector<std::size_t>> low(building.rings.size()), high(building.rings.size());
    for (std::size_t r = 0; r < building.rings.size(); ++r) {
      for (const auto& p : building.rings[r]) {
        low[r].push_back(vertices.size());
        vertices.push_back({tidy(p.x, 1e-6), tidy(p.y, 1e-6), 0.0});
        high[r].push_back(vertices.size());
        vertices.push_back({tidy(p.x, 1e-6), tidy(p.y, 1e-6), tidy(word.height_m, 1e-6)});
      }
    }
    // Roof: the rings as they are (exterior counter-clockwise from above); floor: reversed.
    json roof = json::array(), floor = json::array();
    for (std::size_t r = 0; r < building.rings.size(); ++r) {
      roof.push_back(high[r]);
      floor.push_back(json(std::vector<std::size_t>(low[r].rbegin(), low[r].rend())));
    }
    shell.push_back(roof);
    shell.push_back(floor);
    // Walls: edge a -> b of a ring (interior on its left) faces outward as a0 b0 b1 a1.
    for (std::size_t r = 0; r < building.rings.size(); ++r) {
      const std::size_t n = building.rings[r].size();
      for (std::size_t i = 0; i < n; ++i) {
        const std::size_t j = (i + 1) % n;
        shell.push_back(json::array({json::array({low[r][i], low[r][j], high[r][j], high[r][i]})}));
      }
    }
    solids.push_back(json::array({shell}));
  }
  return {{"type", "MultiSolid"}, {"lod", "1"}, {"boundaries", solids}};
}

}  // namespace

json city_json(const city_model& model, const std::string& title) {
  json templates = json::array(), template_vertices = json::array();
  for (const auto& word : model.words) templates.push_back(template_of(word, template_vertices));

  // Reference points, quantised to millimetres by the file's transform.
  double min_x = std::numeric_limits<double>::max(), min_y = min_x, max_x = -min_x, max_y = -min_x, max_z = 0;
  for (const auto& inst : model.instances) {
    const auto& word = model.words[inst.word];
    max_z = std::max(max_z, word.height_m);
    for (const auto& b : word.buildings)
      for (const auto& ring : b.rings)
        for (const auto& p : ring) {
          const auto q = inst.transform.apply(p);
          min_x = std::min(min_x, q.x), max_x = std::max(max_x, q.x), min_y = std::min(min_y, q.y), max_y = std::max(max_y, q.y);
        }
  }
  if (model.instances.empty()) min_x = min_y = max_x = max_y = 0;
  const double scale = 0.001;
  const double origin_x = std::floor(min_x), origin_y = std::floor(min_y);
  json vertices = json::array(), objects = json::object();
  for (const auto& inst : model.instances) {
    const auto& word = model.words[inst.word];
    const auto& t = inst.transform;
    const std::size_t reference = vertices.size();
    vertices.push_back({std::llround((t.tx - origin_x) / scale), std::llround((t.ty - origin_y) / scale), 0});
    const json matrix = {tidy(t.a, 1e-12), tidy(t.b, 1e-12), 0.0, 0.0, tidy(t.c, 1e-12), tidy(t.d, 1e-12), 0.0, 0.0,
                         0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0};
    json attributes = {{"structure_id", inst.structure_id},
                       {"word_id", inst.word_id},
                       {"word_structure_id", word.structure_id},
                       {"measuredHeight", word.height_m},
                       {"height_defaulted", word.height_defaulted},
                       {"mirrored", t.mirrored()},
                       {"rotation_deg", tidy(t.rotation_deg(), 1e-9)},
                       {"building_count", word.buildings.size()}};
    objects["structure-" + std::to_string(inst.structure_id)] = {
        {"type", "GenericCityObject"},
        {"attributes", attributes},
        {"geometry", json::array({{{"type", "GeometryInstance"}, {"template", inst.word}, {"boundaries", {reference}}, {"transformationMatrix", matrix}}})}};
  }
  json metadata = {{"title", title},
                   {"geographicalExtent", {tidy(min_x, 1e-3), tidy(min_y, 1e-3), 0.0, tidy(max_x, 1e-3), tidy(max_y, 1e-3), tidy(max_z, 1e-3)}}};
  if (!model.crs.uri.empty()) metadata["referenceSystem"] = model.crs.uri;
  return {{"type", "CityJSON"},
          {"version", "2.0"},
          {"transform", {{"scale", {scale, scale, scale}}, {"translate", {origin_x, origin_y, 0.0}}}},
          {"metadata", metadata},
          {"CityObjects", objects},
          {"vertices", vertices},
          {"geometry-templates", {{"templates", templates}, {"vertices-templates", template_vertices}}}};
}

}  // namespace urbandict::exporting
