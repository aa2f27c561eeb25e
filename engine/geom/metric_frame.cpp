#include "geom/metric_frame.hpp"

#include <cmath>
#include <limits>

#include <GeographicLib/PolygonArea.hpp>

#include "core/error.hpp"

namespace urbandict::geom {
namespace {

GeographicLib::Geodesic ellipsoid_of(PJ_CONTEXT* ctx, PJ* crs) {
  pj_ptr ellipsoid(proj_get_ellipsoid(ctx, crs));
  double a = 0, b = 0, inverse_flattening = 0;
  int computed = 0;
  if (!ellipsoid || proj_ellipsoid_get_parameters(ctx, ellipsoid.get(), &a, &b, &computed, &inverse_flattening) == 0)
    return GeographicLib::Geodesic::WGS84();
  return GeographicLib::Geodesic(a, inverse_flattening > 0 ? 1.0 / inverse_flattening : 0.0);
}

}  // namespace

proj_context::proj_context() : m_ctx(proj_context_create()) {
  // Network grids are never fetched: a run must not depend on a connection.
  proj_context_set_enable_network(m_ctx, 0);
  // PROJ would print its complaints to stderr; every failure reaches the user as an error
  // naming the layer instead.
  proj_log_func(m_ctx, nullptr, [](void*, int, const char*) {});
}

proj_context::~proj_context() { proj_context_destroy(m_ctx); }

metric_frame::metric_frame(const proj_context& ctx, const std::string& crs_wkt, const std::string& what)
    : m_ctx(ctx.get()), m_crs(proj_create(ctx.get(), crs_wkt.c_str())), m_geodesic(GeographicLib::Geodesic::WGS84()) {
  if (!m_crs) throw error(status::input_invalid, what + ": PROJ cannot read its CRS");
  pj_ptr geodetic(proj_crs_get_geodetic_crs(m_ctx, m_crs.get()));
  if (!geodetic)
    throw error(status::input_invalid, what + ": its CRS '" + std::string(proj_get_name(m_crs.get())) +
                                           "' has no geodetic datum, so its coordinates cannot be placed on the Earth or measured in metres");
  const PJ_TYPE type = proj_get_type(m_crs.get());
  m_geographic = type == PJ_TYPE_GEOGRAPHIC_2D_CRS || type == PJ_TYPE_GEOGRAPHIC_3D_CRS;
  m_geodesic = ellipsoid_of(m_ctx, m_crs.get());
  if (!m_geographic) {
    pj_ptr cs(proj_crs_get_coordinate_system(m_ctx, m_crs.get()));
    double factor = 0;
    if (cs && proj_cs_get_axis_info(m_ctx, cs.get(), 0, nullptr, nullptr, nullptr, &factor, nullptr, nullptr, nullptr) && factor > 0)
      m_unit_to_metre = factor;
  }
  pj_ptr raw(proj_create_crs_to_crs_from_pj(m_ctx, m_crs.get(), geodetic.get(), nullptr, nullptr));
  if (raw) m_to_lonlat.reset(proj_normalize_for_visualization(m_ctx, raw.get()));
  if (!m_to_lonlat) throw error(status::input_invalid, what + ": PROJ cannot convert its CRS to longitude/latitude");
  m_has_inverse = proj_pj_info(m_to_lonlat.get()).has_inverse != 0;
}

metric_frame::metric_frame(const proj_context& ctx, const metric_frame& same)
    : m_ctx(ctx.get()), m_crs(proj_clone(ctx.get(), same.m_crs.get())), m_to_lonlat(proj_clone(ctx.get(), same.m_to_lonlat.get())),
      m_has_inverse(same.m_has_inverse), m_unit_to_metre(same.m_unit_to_metre), m_geographic(same.m_geographic), m_geodesic(same.m_geodesic) {
  if (!m_crs || !m_to_lonlat) throw error(status::internal, "PROJ could not copy a CRS and its transformation for another thread");
}

point metric_frame::to_lonlat(double x, double y) const {
  PJ_COORD c = proj_coord(x, y, 0, 0);
  PJ_COORD r = proj_trans(m_to_lonlat.get(), PJ_FWD, c);
  if (!std::isfinite(r.xy.x) || !std::isfinite(r.xy.y) || r.xy.x == HUGE_VAL) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return {nan, nan};
  }
  return {r.xy.x, r.xy.y};
}

bool metric_frame::rings_lonlat(const geos_context& geos, const GEOSGeometry* g, std::vector<lonlat_ring>& out) const {
  out.clear();
  bool ok = true;
  for_each_ring(geos, g, [&](const GEOSCoordSequence* seq, bool shell) {
    unsigned int n = 0;
    GEOSCoordSeq_getSize_r(geos.handle(), seq, &n);
    lonlat_ring ring;
    ring.shell = shell;
    ring.lon.resize(n);
    ring.lat.resize(n);
    for (unsigned int i = 0; i < n; ++i) GEOSCoordSeq_getXY_r(geos.handle(), seq, i, &ring.lon[i], &ring.lat[i]);
    const std::vector<double> x = ring.lon, y = ring.lat;
    proj_trans_generic(m_to_lonlat.get(), PJ_FWD, ring.lon.data(), sizeof(double), n, ring.lat.data(), sizeof(double), n,
                       nullptr, 0, 0, nullptr, 0, 0);
    for (unsigned int i = 0; i < n && ok; ++i)
      ok = std::isfinite(ring.lon[i]) && std::isfinite(ring.lat[i]) && std::abs(ring.lat[i]) <= 90.0 && std::abs(ring.lon[i]) <= 540.0;
    // Outside a projection's domain PROJ may still answer, with a point that maps back elsewhere
    // (Web Mercator folds any northing beyond 2e7 onto the pole, and wraps eastings): only
    // coordinates that come back from longitude/latitude as they were are a place on the body.
    if (ok && m_has_inverse) {
      std::vector<double> bx = ring.lon, by = ring.lat;
      proj_trans_generic(m_to_lonlat.get(), PJ_INV, bx.data(), sizeof(double), n, by.data(), sizeof(double), n, nullptr, 0, 0, nullptr, 0, 0);
      for (unsigned int i = 0; i < n && ok; ++i)
        ok = std::abs(bx[i] - x[i]) <= 1e-3 + 1e-7 * std::abs(x[i]) && std::abs(by[i] - y[i]) <= 1e-3 + 1e-7 * std::abs(y[i]);
    }
    out.push_back(std::move(ring));
  });
  return ok;
}

bool metric_frame::lonlat_to(const std::string& target_wkt, std::vector<double>& x, std::vector<double>& y) const {
  pj_ptr target(proj_create(m_ctx, target_wkt.c_str()));
  pj_ptr geodetic(proj_crs_get_geodetic_crs(m_ctx, m_crs.get()));
  if (!target || !geodetic) return false;
  pj_ptr target_geodetic(proj_crs_get_geodetic_crs(m_ctx, target.get()));
  if (!target_geodetic) return false;  // an engineering CRS: nowhere on the Earth
  pj_ptr raw(proj_create_crs_to_crs_from_pj(m_ctx, geodetic.get(), target.get(), nullptr, nullptr));
  if (!raw) return false;
  pj_ptr transform(proj_normalize_for_visualization(m_ctx, raw.get()));
  if (!transform) return false;
  std::vector<double> tx = x, ty = y;
  proj_trans_generic(transform.get(), PJ_FWD, tx.data(), sizeof(double), tx.size(), ty.data(), sizeof(double), ty.size(),
                     nullptr, 0, 0, nullptr, 0, 0);
  x = std::move(tx);
  y = std::move(ty);
  return true;
}

bool metric_frame::from_lonlat(std::vector<double>& x, std::vector<double>& y) const {
  if (x.size() != y.size()) return false;
  proj_trans_generic(m_to_lonlat.get(), PJ_INV, x.data(), sizeof(double), x.size(), y.data(), sizeof(double), y.size(), nullptr, 0, 0,
                     nullptr, 0, 0);
  for (std::size_t i = 0; i < x.size(); ++i)
    if (!std::isfinite(x[i]) || !std::isfinite(y[i]) || x[i] == HUGE_VAL || y[i] == HUGE_VAL) return false;
  return true;
}

ground_measure measure(const metric_frame& frame, const std::vector<lonlat_ring>& rings) {
  ground_measure m;
  for (const auto& ring : rings) {
    GeographicLib::PolygonArea polygon(frame.geodesic());
    // The ring is closed: PolygonArea closes it itself, so the repeated last point is left out.
    const std::size_t n = ring.lon.size() > 1 ? ring.lon.size() - 1 : ring.lon.size();
    for (std::size_t i = 0; i < n; ++i) polygon.AddPoint(ring.lat[i], ring.lon[i]);
    double perimeter = 0, area = 0;
    polygon.Compute(false, true, perimeter, area);
    m.area_m2 += ring.shell ? std::abs(area) : -std::abs(area);
    m.perimeter_m += perimeter;
  }
  return m;
}

local_shape to_local(const metric_frame& frame, const std::vector<lonlat_ring>& rings, double lon0, double lat0) {
  const GeographicLib::AzimuthalEquidistant aeqd(frame.geodesic());
  local_shape shape;
  for (const auto& ring : rings) {
    std::vector<point> pts(ring.lon.size());
    for (std::size_t i = 0; i < pts.size(); ++i) {
      double azimuth = 0, scale = 0;
      aeqd.Forward(lat0, lon0, ring.lat[i], ring.lon[i], pts[i].x, pts[i].y, azimuth, scale);
    }
    if (ring.shell) {
      shape.push_back(local_polygon{std::move(pts), {}});
    } else if (!shape.empty()) {
      shape.back().holes.push_back(std::move(pts));
    }
  }
  return shape;
}

double layer_axis_turn(const metric_frame& frame, double lon0, double lat0) {
  std::vector<double> x{lon0}, y{lat0};
  if (!frame.from_lonlat(x, y)) return NAN;
  // A metre's step either way along the layer's x axis (a hundred-thousandth of a degree in
  // lon/lat). Taken one way only, a parallel's curve away from the geodesic east leaves some
  // 6e-8 rad where the axes agree; either way, it cancels.
  const double step = frame.geographic() ? 1e-5 : 1.0 / frame.unit_to_metre();
  const GeographicLib::AzimuthalEquidistant aeqd(frame.geodesic());
  point local[2];
  for (int side = 0; side < 2; ++side) {
    const point p = frame.to_lonlat(x[0] + (side == 0 ? -step : step), y[0]);
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) return NAN;
    double azimuth = 0, scale = 0;
    aeqd.Forward(lat0, lon0, p.y, p.x, local[side].x, local[side].y, azimuth, scale);
  }
  return std::atan2(local[1].y - local[0].y, local[1].x - local[0].x);
}

std::vector<lonlat_ring> from_local(const metric_frame& frame, const local_shape& shape, double lon0, double lat0) {
  const GeographicLib::AzimuthalEquidistant aeqd(frame.geodesic());
  std::vector<lonlat_ring> rings;
  auto add = [&](const std::vector<point>& pts, bool shell) {
    lonlat_ring ring;
    ring.shell = shell;
    ring.lon.resize(pts.size());
    ring.lat.resize(pts.size());
    for (std::size_t i = 0; i < pts.size(); ++i) {
      double azimuth = 0, scale = 0;
      aeqd.Reverse(lat0, lon0, pts[i].x, pts[i].y, ring.lat[i], ring.lon[i], azimuth, scale);
      // GeographicLib gives longitudes in [-180, 180): a shape across the antimeridian would
      // come back with vertices at both ends of the world. Each stays on the side of the
      // frame's centre (180.001 beside 179.999, as the layer has it), which PROJ takes into
      // any CRS the same way.
      ring.lon[i] = lon0 + std::remainder(ring.lon[i] - lon0, 360.0);
    }
    rings.push_back(std::move(ring));
  };
  for (const auto& polygon : shape) {
    add(polygon.shell, true);
    for (const auto& hole : polygon.holes) add(hole, false);
  }
  return rings;
}

}  // namespace urbandict::geom
