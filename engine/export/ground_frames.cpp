#include "export/ground_frames.hpp"

#include <cmath>

#include <gdal_priv.h>
#include <ogr_geometry.h>

#include "core/error.hpp"
#include "export/city_model.hpp"

namespace urbandict::exporting {

ground_frames::ground_frames(const std::string& layer_wkt, const std::string& raster_wkt, const double geotransform[6], const std::string& what)
    : m_frame(m_ctx, layer_wkt, what), m_aeqd(m_frame.geodesic()) {
  for (int i = 0; i < 6; ++i) m_geotransform[i] = geotransform[i];
  if (!GDALInvGeoTransform(m_geotransform, m_inverse)) throw error(status::input_invalid, what + ": the raster's geotransform cannot be inverted");
  geom::pj_ptr layer(proj_create(m_ctx.get(), layer_wkt.c_str()));
  geom::pj_ptr raster(proj_create(m_ctx.get(), raster_wkt.c_str()));
  geom::pj_ptr geodetic(layer ? proj_crs_get_geodetic_crs(m_ctx.get(), layer.get()) : nullptr);
  geom::pj_ptr raw(geodetic && raster ? proj_create_crs_to_crs_from_pj(m_ctx.get(), geodetic.get(), raster.get(), nullptr, nullptr) : nullptr);
  if (raw) m_to_raster.reset(proj_normalize_for_visualization(m_ctx.get(), raw.get()));
  if (!m_to_raster) throw error(status::input_invalid, what + ": PROJ cannot relate the result's CRS to the raster's");
}

ground_frames::~ground_frames() = default;

geom::point ground_frames::local(geom::point origin, geom::point lonlat) const {
  double x = 0, y = 0;
  m_aeqd.Forward(origin.y, origin.x, lonlat.y, lonlat.x, x, y);
  return {x, y};
}

geom::point ground_frames::lonlat_of_local(geom::point origin, geom::point xy) const {
  double lat = 0, lon = 0;
  m_aeqd.Reverse(origin.y, origin.x, xy.x, xy.y, lat, lon);
  // Kept on the origin's side of the antimeridian, as the shapes are.
  lon = origin.x + std::remainder(lon - origin.x, 360.0);
  return {lon, lat};
}

bool ground_frames::lonlat_to_pixels(std::vector<geom::point>& points) const {
  for (auto& p : points) {
    const PJ_COORD r = proj_trans(m_to_raster.get(), PJ_FWD, proj_coord(p.x, p.y, 0, 0));
    if (!std::isfinite(r.xy.x) || !std::isfinite(r.xy.y) || r.xy.x == HUGE_VAL) return false;
    p = {m_inverse[0] + m_inverse[1] * r.xy.x + m_inverse[2] * r.xy.y, m_inverse[3] + m_inverse[4] * r.xy.x + m_inverse[5] * r.xy.y};
  }
  return true;
}

bool ground_frames::pixels_to_lonlat(std::vector<geom::point>& points) const {
  for (auto& p : points) {
    const double x = m_geotransform[0] + m_geotransform[1] * p.x + m_geotransform[2] * p.y;
    const double y = m_geotransform[3] + m_geotransform[4] * p.x + m_geotransform[5] * p.y;
    const PJ_COORD r = proj_trans(m_to_raster.get(), PJ_INV, proj_coord(x, y, 0, 0));
    if (!std::isfinite(r.xy.x) || !std::isfinite(r.xy.y) || r.xy.x == HUGE_VAL) return false;
    p = {r.xy.x, r.xy.y};
  }
  return true;
}

std::vector<std::vector<std::vector<geom::point>>> ground_frames::local_polygons(const OGRGeometry& g, geom::point origin) const {
  auto polygons = polygons_of(g);
  for (auto& polygon : polygons)
    for (auto& ring : polygon)
      for (auto& p : ring) p = local(origin, lonlat_of_layer(p));
  return polygons;
}

std::vector<std::vector<std::vector<geom::point>>> ground_frames::pixel_polygons(const OGRGeometry& g) const {
  auto polygons = polygons_of(g);
  for (auto& polygon : polygons)
    for (auto& ring : polygon) {
      for (auto& p : ring) p = lonlat_of_layer(p);
      if (!lonlat_to_pixels(ring)) ring.clear();
    }
  return polygons;
}

geom::point ground_frames::origin_of(const OGRGeometry& g) const {
  OGRPoint c;
  if (g.Centroid(&c) != OGRERR_NONE) return {NAN, NAN};
  return lonlat_of_layer({c.getX(), c.getY()});
}

affine_map affine_through(const geom::point corners[4], double w, double h, double& residual) {
  affine_map m;
  m.x0 = corners[0].x;
  m.y0 = corners[0].y;
  m.xu = (corners[1].x - corners[0].x) / w;
  m.yu = (corners[1].y - corners[0].y) / w;
  m.xv = (corners[2].x - corners[0].x) / h;
  m.yv = (corners[2].y - corners[0].y) / h;
  const geom::point fourth = m.apply(w, h);
  residual = std::hypot(fourth.x - corners[3].x, fourth.y - corners[3].y);
  return m;
}

std::unique_ptr<OGRGeometry> parsed_geometry(const std::vector<unsigned char>& wkb, const std::string& where) {
  OGRGeometry* parsed = nullptr;
  if (wkb.empty() || OGRGeometryFactory::createFromWkb(wkb.data(), nullptr, &parsed, wkb.size()) != OGRERR_NONE || parsed == nullptr)
    throw error(status::input_invalid, where + ": has no readable geometry");
  std::unique_ptr<OGRGeometry> g(parsed);
  if (g->IsEmpty()) throw error(status::input_invalid, where + ": has an empty geometry");
  return g;
}

bool inside(const std::vector<std::vector<std::vector<geom::point>>>& polygons, geom::point p) {
  bool odd = false;
  for (const auto& polygon : polygons)
    for (const auto& ring : polygon)
      for (std::size_t i = 0, n = ring.size(), j = n - 1; i < n; j = i++) {
        const geom::point& a = ring[i];
        const geom::point& b = ring[j];
        if ((a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x) odd = !odd;
      }
  return odd;
}

}  // namespace urbandict::exporting
