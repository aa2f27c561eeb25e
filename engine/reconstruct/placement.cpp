#include "reconstruct/placement.hpp"

#include <cmath>

namespace urbandict::reconstruct {

geom::local_shape place(const geom::local_shape& word_shape, const placement& p) {
  const double a = p.rotation_deg * M_PI / 180.0;
  const double c = std::cos(a), s = std::sin(a);
  const double flip = p.mirrored ? -1.0 : 1.0;
  auto move = [&](const geom::point& q) {
    const double x = q.x - p.word_centroid.x;
    const double y = flip * (q.y - p.word_centroid.y);
    return geom::point{c * x - s * y + p.target_centroid.x, s * x + c * y + p.target_centroid.y};
  };
  geom::local_shape out;
  out.reserve(word_shape.size());
  for (const auto& polygon : word_shape) {
    geom::local_polygon moved;
    moved.shell.reserve(polygon.shell.size());
    for (const auto& q : polygon.shell) moved.shell.push_back(move(q));
    for (const auto& hole : polygon.holes) {
      std::vector<geom::point> h;
      h.reserve(hole.size());
      for (const auto& q : hole) h.push_back(move(q));
      moved.holes.push_back(std::move(h));
    }
    out.push_back(std::move(moved));
  }
  return out;
}

namespace {

GEOSGeometry* ring_of(GEOSContextHandle_t h, const std::vector<geom::point>& pts) {
  GEOSCoordSequence* seq = GEOSCoordSeq_create_r(h, static_cast<unsigned>(pts.size()), 2);
  if (seq == nullptr) return nullptr;
  for (std::size_t i = 0; i < pts.size(); ++i) GEOSCoordSeq_setXY_r(h, seq, static_cast<unsigned>(i), pts[i].x, pts[i].y);
  return GEOSGeom_createLinearRing_r(h, seq);
}

// Builds a MultiPolygon from rings in any coordinates (xy pairs per ring, shells first).
geom::geometry_ptr multipolygon(const geom::geos_context& geos, const geom::local_shape& shape) {
  const GEOSContextHandle_t h = geos.handle();
  std::vector<GEOSGeometry*> polygons;
  for (const auto& polygon : shape) {
    if (polygon.shell.size() < 4) continue;
    GEOSGeometry* shell = ring_of(h, polygon.shell);
    if (shell == nullptr) continue;
    std::vector<GEOSGeometry*> holes;
    for (const auto& hole : polygon.holes)
      if (hole.size() >= 4)
        if (GEOSGeometry* r = ring_of(h, hole)) holes.push_back(r);
    GEOSGeometry* g = GEOSGeom_createPolygon_r(h, shell, holes.data(), static_cast<unsigned>(holes.size()));
    if (g != nullptr) polygons.push_back(g);
  }
  return geom::own(geos, GEOSGeom_createCollection_r(h, GEOS_MULTIPOLYGON, polygons.data(), static_cast<unsigned>(polygons.size())));
}

double area_of(const geom::geos_context& geos, const GEOSGeometry* g) {
  double a = 0;
  return GEOSArea_r(geos.handle(), g, &a) == 1 ? a : NAN;
}

}  // namespace

geom::geometry_ptr local_geometry(const geom::geos_context& geos, const geom::local_shape& shape) { return multipolygon(geos, shape); }

std::optional<double> iou(const geom::geos_context& geos, const geom::local_shape& original, const geom::local_shape& placed) {
  const auto a = multipolygon(geos, original);
  const auto b = multipolygon(geos, placed);
  if (!a || !b) return std::nullopt;
  const auto both = geom::own(geos, GEOSIntersection_r(geos.handle(), a.get(), b.get()));
  if (!both) return std::nullopt;
  const double inter = area_of(geos, both.get());
  const double uni = area_of(geos, a.get()) + area_of(geos, b.get()) - inter;
  if (!std::isfinite(inter) || !std::isfinite(uni)) return std::nullopt;
  return uni > 0 ? inter / uni : 0.0;
}

std::optional<fit> measure_fit(const geom::geos_context& geos, const geom::local_shape& original, const geom::local_shape& placed) {
  const auto overlap = iou(geos, original, placed);
  if (!overlap) return std::nullopt;
  const auto a = multipolygon(geos, original);
  const auto b = multipolygon(geos, placed);
  const auto ba = geom::own(geos, GEOSBoundary_r(geos.handle(), a.get()));
  const auto bb = geom::own(geos, GEOSBoundary_r(geos.handle(), b.get()));
  if (!ba || !bb) return std::nullopt;
  double hausdorff = 0;
  // Densified so the distance is that of the boundaries, not only of their vertices.
  if (GEOSHausdorffDistanceDensify_r(geos.handle(), ba.get(), bb.get(), 0.25, &hausdorff) != 1) return std::nullopt;
  return fit{*overlap, hausdorff};
}

std::vector<unsigned char> layer_wkb(const geom::geos_context& geos, const geom::metric_frame& frame, const geom::local_shape& shape,
                                     geom::point origin_lonlat) {
  const auto rings = geom::from_local(frame, shape, origin_lonlat.x, origin_lonlat.y);
  geom::local_shape native;
  for (const auto& ring : rings) {
    std::vector<double> x = ring.lon, y = ring.lat;
    if (!frame.from_lonlat(x, y)) return {};
    std::vector<geom::point> pts(x.size());
    for (std::size_t i = 0; i < pts.size(); ++i) pts[i] = {x[i], y[i]};
    if (ring.shell) native.push_back(geom::local_polygon{std::move(pts), {}});
    else if (!native.empty()) native.back().holes.push_back(std::move(pts));
  }
  const auto g = multipolygon(geos, native);
  if (!g) return {};
  return geom::to_wkb(geos, g.get());
}

}  // namespace urbandict::reconstruct
