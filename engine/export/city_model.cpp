#include "export/city_model.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>

#include <GeographicLib/Geodesic.hpp>
#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>

#include "core/error.hpp"
#include "io/gdal_errors.hpp"
#include "io/result_source.hpp"

namespace urbandict::exporting {
namespace {

constexpr double pi = 3.14159265358979323846;

struct transform_deleter {
  void operator()(OGRCoordinateTransformation* t) const noexcept { OGRCoordinateTransformation::DestroyCT(t); }
};
using transform_ptr = std::unique_ptr<OGRCoordinateTransformation, transform_deleter>;

OGRSpatialReference srs_from_wkt(const std::string& wkt) {
  OGRSpatialReference srs;
  srs.importFromWkt(wkt.c_str());
  srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  return srs;
}

std::string wkt_of(const OGRSpatialReference& srs) {
  char* text = nullptr;
  const char* const options[] = {"FORMAT=WKT2_2019", nullptr};
  srs.exportToWkt(&text, options);
  std::string wkt = text != nullptr ? text : "";
  CPLFree(text);
  return wkt;
}

double signed_area(const std::vector<geom::point>& ring) {
  double twice = 0;
  for (std::size_t i = 0, n = ring.size(); i < n; ++i) {
    const auto& p = ring[i];
    const auto& q = ring[(i + 1) % n];
    twice += p.x * q.y - q.x * p.y;
  }
  return 0.5 * twice;
}

}  // namespace

std::vector<std::vector<std::vector<geom::point>>> polygons_of(const OGRGeometry& g) {
  std::vector<std::vector<std::vector<geom::point>>> out;
  auto add = [&](const OGRPolygon& polygon) {
    std::vector<std::vector<geom::point>> rings;
    for (const OGRLinearRing* ring : polygon) {
      std::vector<geom::point> points;
      for (const OGRPoint& p : *ring) points.push_back({p.getX(), p.getY()});
      if (points.size() > 1 && points.front().x == points.back().x && points.front().y == points.back().y) points.pop_back();
      rings.push_back(std::move(points));
    }
    out.push_back(std::move(rings));
  };
  const auto type = wkbFlatten(g.getGeometryType());
  if (type == wkbPolygon) add(*g.toPolygon());
  if (type == wkbMultiPolygon)
    for (const OGRPolygon* p : *g.toMultiPolygon()) add(*p);
  return out;
}

std::vector<geom::point> vertices_of(const OGRGeometry& g) {
  std::vector<geom::point> all;
  for (const auto& polygon : polygons_of(g))
    for (const auto& ring : polygon) all.insert(all.end(), ring.begin(), ring.end());
  return all;
}

namespace {

// A footprint relative to `origin`, exterior counter-clockwise, holes clockwise, repeated
// vertices dropped; degenerate rings left out.
std::vector<footprint> footprints_of(const OGRGeometry& g, geom::point origin) {
  std::vector<footprint> out;
  for (auto& polygon : polygons_of(g)) {
    footprint f;
    for (std::size_t r = 0; r < polygon.size(); ++r) {
      std::vector<geom::point> ring;
      for (const auto& p : polygon[r]) {
        const geom::point q{p.x - origin.x, p.y - origin.y};
        if (ring.empty() || std::hypot(q.x - ring.back().x, q.y - ring.back().y) > 1e-9) ring.push_back(q);
      }
      while (ring.size() > 1 && std::hypot(ring.front().x - ring.back().x, ring.front().y - ring.back().y) <= 1e-9) ring.pop_back();
      if (ring.size() < 3 || std::abs(signed_area(ring)) < 1e-12) {
        if (r == 0) break;
        continue;
      }
      const bool ccw = signed_area(ring) > 0;
      if ((r == 0) != ccw) std::reverse(ring.begin(), ring.end());
      f.rings.push_back(std::move(ring));
    }
    if (!f.rings.empty()) out.push_back(std::move(f));
  }
  return out;
}

}  // namespace

similarity2 fit_similarity(const std::vector<geom::point>& from, const std::vector<geom::point>& to, bool mirrored, double& residual) {
  const double m = mirrored ? -1.0 : 1.0;
  const auto n = static_cast<double>(from.size());
  geom::point fc{0, 0}, tc{0, 0};
  for (std::size_t i = 0; i < from.size(); ++i) {
    fc.x += from[i].x / n;
    fc.y += m * from[i].y / n;
    tc.x += to[i].x / n;
    tc.y += to[i].y / n;
  }
  double dot = 0, cross = 0, norm = 0;
  for (std::size_t i = 0; i < from.size(); ++i) {
    const double ux = from[i].x - fc.x, uy = m * from[i].y - fc.y;
    const double vx = to[i].x - tc.x, vy = to[i].y - tc.y;
    dot += ux * vx + uy * vy;
    cross += ux * vy - uy * vx;
    norm += ux * ux + uy * uy;
  }
  const double scale = norm > 0 ? std::hypot(dot, cross) / norm : 1.0;
  const double theta = std::atan2(cross, dot);
  const double cs = scale * std::cos(theta), sn = scale * std::sin(theta);
  // [a b; c d] = s R(theta) diag(1, m)
  similarity2 t;
  t.a = cs;
  t.b = -sn * m;
  t.c = sn;
  t.d = cs * m;
  t.tx = tc.x - (cs * fc.x - sn * fc.y);
  t.ty = tc.y - (sn * fc.x + cs * fc.y);
  residual = 0;
  for (std::size_t i = 0; i < from.size(); ++i) {
    const auto p = t.apply(from[i]);
    residual = std::max(residual, std::hypot(p.x - to[i].x, p.y - to[i].y));
  }
  return t;
}

namespace {

geom::point centroid_of(const OGRGeometry& g) {
  OGRPoint c;
  if (g.Centroid(&c) != OGRERR_NONE) return {NAN, NAN};
  return {c.getX(), c.getY()};
}

// A geometry of the result (WKB in the layers' CRS) in the export CRS, or an error naming it.
std::unique_ptr<OGRGeometry> geometry_in(const io::wkb_bytes& wkb, OGRCoordinateTransformation* to_export, const std::string& where) {
  OGRGeometry* parsed = nullptr;
  if (wkb.empty() || OGRGeometryFactory::createFromWkb(wkb.data(), nullptr, &parsed, wkb.size()) != OGRERR_NONE || parsed == nullptr)
    throw error(status::input_invalid, where + ": has no readable geometry");
  std::unique_ptr<OGRGeometry> g(parsed);
  if (g->IsEmpty()) throw error(status::input_invalid, where + ": has an empty geometry");
  if (to_export != nullptr && g->transform(to_export) != OGRERR_NONE)
    throw error(status::input_invalid, where + ": PROJ cannot take it into the export CRS");
  return g;
}

}  // namespace

similarity2 similarity2::inverse() const {
  const double det = a * d - b * c;
  similarity2 i;
  i.a = d / det;
  i.b = -b / det;
  i.c = -c / det;
  i.d = a / det;
  i.tx = -(i.a * tx + i.b * ty);
  i.ty = -(i.c * tx + i.d * ty);
  return i;
}

double similarity2::scale() const { return std::sqrt(std::abs(a * d - b * c)); }

double similarity2::rotation_deg() const {
  double degrees = std::atan2(c, a) * 180.0 / pi;
  return degrees < 0 ? degrees + 360.0 : degrees;
}

export_crs choose_export_crs(const std::string& layer_wkt, geom::point centre) {
  const OGRSpatialReference layer = srs_from_wkt(layer_wkt);
  OGRSpatialReference wgs84;
  wgs84.SetWellKnownGeogCS("WGS84");
  wgs84.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  const transform_ptr to_lonlat(OGRCreateCoordinateTransformation(&layer, &wgs84));
  if (!to_lonlat) throw error(status::input_invalid, "the result's CRS '" + std::string(layer.GetName() ? layer.GetName() : "") + "' cannot be related to WGS 84");
  auto lonlat = [&](double x, double y) {
    double lon = x, lat = y;
    if (!to_lonlat->Transform(1, &lon, &lat)) return geom::point{NAN, NAN};
    return geom::point{lon, lat};
  };
  const geom::point c = lonlat(centre.x, centre.y);
  if (!std::isfinite(c.x) || !std::isfinite(c.y)) throw error(status::input_invalid, "the result's extent cannot be placed on the Earth");
  export_crs chosen;
  if (layer.IsProjected() && std::abs(layer.GetLinearUnits() - 1.0) < 1e-12) {
    // The scale of the grid at the centre, from 100 units east and north measured on the ellipsoid.
    const GeographicLib::Geodesic& geodesic = GeographicLib::Geodesic::WGS84();
    double east = 0, north = 0;
    const geom::point e = lonlat(centre.x + 100, centre.y), n = lonlat(centre.x, centre.y + 100);
    geodesic.Inverse(c.y, c.x, e.y, e.x, east);
    geodesic.Inverse(c.y, c.x, n.y, n.x, north);
    const double scale = 100.0 / (0.5 * (east + north));
    if (std::abs(scale - 1.0) <= 1e-3) {
      chosen.wkt = wkt_of(layer);
      chosen.name = layer.GetName() ? layer.GetName() : "";
      const char* authority = layer.GetAuthorityName(nullptr);
      const char* code = layer.GetAuthorityCode(nullptr);
      if (authority != nullptr && code != nullptr) {
        chosen.authority = std::string(authority) + ":" + code;
        chosen.uri = "https://www.opengis.net/def/crs/" + std::string(authority) + "/0/" + code;
      }
      chosen.from_result = true;
      chosen.reason = "the result's CRS: projected in metres, scale " + std::to_string(scale) + " at the centre";
      return chosen;
    }
    chosen.reason = "the result's CRS is projected in metres but its scale is " + std::to_string(scale) +
                    " at the centre (more than 0.1 % from true, as Web Mercator away from the equator): the UTM zone of the centre instead";
  } else {
    chosen.reason = layer.IsGeographic() ? "the result's CRS is geographic: the UTM zone of the centre instead"
                                         : "the result's CRS is not in metres: the UTM zone of the centre instead";
  }
  const int zone = std::clamp(static_cast<int>(std::floor((c.x + 180.0) / 6.0)) + 1, 1, 60);
  const int epsg = (c.y >= 0 ? 32600 : 32700) + zone;
  OGRSpatialReference utm;
  if (utm.importFromEPSG(epsg) != OGRERR_NONE) throw error(status::input_open, "PROJ does not know EPSG:" + std::to_string(epsg) + ": its database (proj.db) is missing or incomplete; check PROJ_DATA");
  chosen.wkt = wkt_of(utm);
  chosen.name = utm.GetName() ? utm.GetName() : "";
  chosen.authority = "EPSG:" + std::to_string(epsg);
  chosen.uri = "https://www.opengis.net/def/crs/EPSG/0/" + std::to_string(epsg);
  return chosen;
}

city_model read_city_model(const std::string& result_path, double default_height_m, const progress& progress) {
  io::gdal_error_capture gdal_errors;
  const io::result_dataset result = io::read_result(result_path);
  progress.report(0.3, "3D: result read");
  const std::string where = "result '" + result_path + "'";
  if (result.instances.empty()) throw error(status::input_invalid, where + ": its instances layer is empty");
  // The centre of the instances decides the export CRS (and its UTM zone). In longitude it is
  // the mean of the instances' centres taken as directions: a city across the antimeridian
  // (instances at 179.99 and at -179.99) is centred there, not at 0.
  const OGRSpatialReference source = srs_from_wkt(result.crs_wkt);
  OGREnvelope extent;
  geom::longitude_mean lon_mean;
  for (const auto& inst : result.instances) {
    const auto g = geometry_in(inst.geometry, nullptr, where + ", layer instances, feature " + std::to_string(inst.fid));
    OGREnvelope e;
    g->getEnvelope(&e);
    extent.Merge(e);
    lon_mean.add(0.5 * (e.MinX + e.MaxX));
  }
  const double centre_x = source.IsGeographic() ? lon_mean.degrees() : 0.5 * (extent.MinX + extent.MaxX);
  city_model model;
  model.crs = choose_export_crs(result.crs_wkt, {centre_x, 0.5 * (extent.MinY + extent.MaxY)});
  const OGRSpatialReference target = srs_from_wkt(model.crs.wkt);
  transform_ptr to_export;
  if (!model.crs.from_result) {
    to_export.reset(OGRCreateCoordinateTransformation(&source, &target));
    if (!to_export) throw error(status::input_invalid, where + ": PROJ cannot relate its CRS to " + model.crs.authority + io::gdal_says(gdal_errors));
  }

  // The words: their parcels (for the fit), heights and own buildings.
  struct word_row {
    const io::result_word* row = nullptr;
    std::vector<geom::point> parcel;   // vertices, relative to the origin
    geom::point origin;
    OGRMultiPolygon buildings;         // the word's own buildings, in the export CRS
    std::vector<std::int64_t> building_fids;
  };
  std::map<std::int64_t, word_row> words;
  std::map<std::int64_t, std::int64_t> word_of_structure;
  for (const auto& row : result.words) {
    word_row w;
    w.row = &row;
    const auto g = geometry_in(row.geometry, to_export.get(), where + ", layer dictionary, feature " + std::to_string(row.fid));
    w.origin = centroid_of(*g);
    for (const auto& p : vertices_of(*g)) w.parcel.push_back({p.x - w.origin.x, p.y - w.origin.y});
    word_of_structure[row.structure_id] = row.word_id;
    words.emplace(row.word_id, std::move(w));
  }
  model.words_in_result = static_cast<std::int64_t>(words.size());
  // A word's buildings: the instance_buildings rows of its own structure (the word laid on itself).
  for (const auto& row : result.instance_buildings) {
    const auto own = word_of_structure.find(row.structure_id);
    if (own == word_of_structure.end() || own->second != row.word_id) continue;
    auto& w = words.at(own->second);
    const auto g = geometry_in(row.geometry, to_export.get(), where + ", layer instance_buildings, feature " + std::to_string(row.fid));
    if (wkbFlatten(g->getGeometryType()) == wkbMultiPolygon) {
      for (const OGRPolygon* p : *g->toMultiPolygon()) w.buildings.addGeometry(p);
    } else {
      w.buildings.addGeometry(g.get());
    }
    w.building_fids.push_back(row.word_building_fid);
  }
  progress.report(0.5, "3D: templates");
  std::map<std::int64_t, std::size_t> template_of;
  for (auto& [id, w] : words) {
    word_template t;
    t.word_id = id;
    t.structure_id = w.row->structure_id;
    t.origin = w.origin;
    t.buildings = footprints_of(w.buildings, w.origin);
    t.building_fids = w.building_fids;
    t.parcel = w.parcel;
    if (w.row->height_m && *w.row->height_m > 0) {
      t.height_m = *w.row->height_m;
    } else if (default_height_m > 0) {
      t.height_m = default_height_m;
      t.height_defaulted = true;
    }
    if (t.buildings.empty() || t.height_m <= 0) continue;
    model.words_defaulted += t.height_defaulted ? 1 : 0;
    template_of[id] = model.words.size();
    model.words.push_back(std::move(t));
  }
  // The placements, fitted in the export CRS.
  for (const auto& row : result.instances) {
    const std::string at = where + ", layer instances, feature " + std::to_string(row.fid);
    progress.check();
    ++model.structures;
    const auto w = words.find(row.word_id);
    if (w == words.end()) throw error(status::input_invalid, at + ": word " + std::to_string(row.word_id) + " is not in the dictionary layer");
    const auto t = template_of.find(row.word_id);
    if (t == template_of.end()) {
      (w->second.buildings.IsEmpty() ? model.skipped_no_buildings : model.skipped_no_height) += 1;
      continue;
    }
    const auto placed = vertices_of(*geometry_in(row.geometry, to_export.get(), at));
    if (placed.size() != w->second.parcel.size() || placed.size() < 2)
      throw error(status::input_invalid, at + ": its geometry has " + std::to_string(placed.size()) + " vertices, its word's " +
                                             std::to_string(w->second.parcel.size()) + "; an instance is its word laid vertex for vertex (was the layer edited?)");
    placed_instance p;
    p.structure_id = row.structure_id;
    p.word_id = row.word_id;
    p.word = t->second;
    p.transform = fit_similarity(w->second.parcel, placed, row.mirrored, p.residual_m);
    model.max_residual_m = std::max(model.max_residual_m, p.residual_m);
    model.max_scale_deviation = std::max(model.max_scale_deviation, std::abs(p.transform.scale() - 1.0));
    const double difference = std::remainder(p.transform.rotation_deg() - row.rotation_deg, 360.0);
    model.max_grid_rotation_difference_deg = std::max(model.max_grid_rotation_difference_deg, std::abs(difference));
    model.instances.push_back(p);
  }
  progress.report(1.0, "3D: placements");
  return model;
}

}  // namespace urbandict::exporting
