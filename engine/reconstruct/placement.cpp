#include "reconstruct/placement.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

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

// A ring GEOS can take as a polygon's: three corners and the closing point at least. Both the
// polygons made for GEOS and the boundaries measured without it keep only these.
bool polygon_ring(const std::vector<geom::point>& ring) { return ring.size() >= 4; }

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
    if (!polygon_ring(polygon.shell)) continue;
    GEOSGeometry* shell = ring_of(h, polygon.shell);
    if (shell == nullptr) continue;
    std::vector<GEOSGeometry*> holes;
    for (const auto& hole : polygon.holes)
      if (polygon_ring(hole))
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

namespace {

// A boundary as segments, in the order of its rings (a segment never joins two rings).
struct segment {
  double x0, y0, dx, dy, length2;
};

// The rings GEOS would take for the shape's boundary: those multipolygon() keeps.
template <class Fn>
void for_each_ring(const geom::local_shape& shape, Fn&& fn) {
  for (const auto& polygon : shape) {
    if (!polygon_ring(polygon.shell)) continue;
    fn(polygon.shell);
    for (const auto& hole : polygon.holes)
      if (polygon_ring(hole)) fn(hole);
  }
}

std::vector<segment> segments_of(const geom::local_shape& shape) {
  std::vector<segment> out;
  for_each_ring(shape, [&](const std::vector<geom::point>& ring) {
    for (std::size_t i = 1; i < ring.size(); ++i) {
      const double dx = ring[i].x - ring[i - 1].x, dy = ring[i].y - ring[i - 1].y;
      out.push_back({ring[i - 1].x, ring[i - 1].y, dx, dy, dx * dx + dy * dy});
    }
  });
  return out;
}

double squared_distance(double px, double py, const segment& s) {
  double t = s.length2 > 0 ? ((px - s.x0) * s.dx + (py - s.y0) * s.dy) / s.length2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  const double ex = px - (s.x0 + t * s.dx), ey = py - (s.y0 + t * s.dy);
  return ex * ex + ey * ey;
}

// The squared distance from `from`'s densified boundary points to the farthest of them from
// `to`'s boundary, at least `floor2`. A point's search over `to` stops at the first segment
// nearer than the largest distance found so far (that point cannot raise it), and starts at
// the segment nearest to the previous point: along one boundary the nearest part of the other
// changes slowly, so most points stop after a segment or two instead of visiting all of them.
double directed_squared(const std::vector<segment>& from, const std::vector<segment>& to, double floor2) {
  // GEOS's points for a densify fraction of 0.25: each segment's start and the three points at
  // its quarters. The rings are closed, so every vertex is some segment's start.
  constexpr int steps = 4;
  double farthest2 = floor2;
  std::size_t start = 0;
  const std::size_t m = to.size();
  for (const auto& s : from)
    for (int i = 0; i < steps; ++i) {
      const double px = s.x0 + static_cast<double>(i) * (s.dx / steps), py = s.y0 + static_cast<double>(i) * (s.dy / steps);
      double nearest2 = std::numeric_limits<double>::infinity();
      std::size_t nearest_at = start;
      for (std::size_t k = 0; k < m; ++k) {
        const std::size_t j = start + k < m ? start + k : start + k - m;
        const double d2 = squared_distance(px, py, to[j]);
        if (d2 < nearest2) {
          nearest2 = d2;
          nearest_at = j;
          if (d2 <= farthest2) break;
        }
      }
      farthest2 = std::max(farthest2, nearest2);
      start = nearest_at;
    }
  return farthest2;
}

}  // namespace

std::optional<double> hausdorff_distance(const geom::local_shape& a, const geom::local_shape& b) {
  const auto sa = segments_of(a), sb = segments_of(b);
  if (sa.empty() || sb.empty()) return std::nullopt;
  return std::sqrt(directed_squared(sb, sa, directed_squared(sa, sb, 0.0)));
}

std::optional<fit> measure_fit(const geom::geos_context& geos, const geom::local_shape& original, const geom::local_shape& placed) {
  const auto overlap = iou(geos, original, placed);
  if (!overlap) return std::nullopt;
  const auto hausdorff = hausdorff_distance(original, placed);
  if (!hausdorff) return std::nullopt;
  return fit{*overlap, *hausdorff};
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
