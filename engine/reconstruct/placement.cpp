#include "reconstruct/placement.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <span>

#include "similarity/sampled_error.hpp"
#include "similarity/signature.hpp"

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

// held_alignment turns the rotation only for errors within this factor of eps: on the 10 000
// tiled city every one of 556 pairs the turns brought within eps stood within 1.01 eps at the
// spectra's angle, while 41 946 they could not rescue cost 82 measurements each.
constexpr double turn_reach = 1.02;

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

namespace {

// The farthest crossing of any of the shapes on each of the n rays from `origin` (as a
// signature's building channel is made); zeros where there is none.
void cast_rays(const std::vector<const geom::local_shape*>& shapes, geom::point origin, std::size_t n, std::vector<double>& out) {
  // Safe per thread: refilled by farthest_crossings on every call, no state across calls.
  thread_local std::vector<double> one;
  out.assign(n, 0.0);
  for (const geom::local_shape* shape : shapes) {
    similarity::farthest_crossings(*shape, origin, n, one);
    for (std::size_t j = 0; j < n; ++j) out[j] = std::max(out[j], one[j]);
  }
}

// The two sets of rays: the local frame's (set 0), and the layer's, cast as rays at 2 pi j / N on
// the shapes turned by -layer_turn about the origin (set 1), which they meet where rays at
// 2 pi j / N + layer_turn meet the shapes. Within 1e-9 rad (lon/lat and Web Mercator, whose x
// axis is east) the two are the same rays: 0.2 um at 200 m, and set 0 is cast.
bool layer_rays_differ(double layer_turn) { return std::isfinite(layer_turn) && std::abs(layer_turn) > 1e-9; }

std::vector<const geom::local_shape*> pointers(const std::vector<geom::local_shape>& shapes) {
  std::vector<const geom::local_shape*> out;
  for (const auto& s : shapes) out.push_back(&s);
  return out;
}

}  // namespace

member_rays::member_rays(const geom::structure& member, const similarity::prepared& pm, double layer_turn)
    : m_member(member),
      m_origin(pm.sig->centroid),
      m_n(static_cast<std::size_t>(pm.sig->samples)),
      m_layer_turn(layer_turn),
      m_back{m_origin, m_origin, -layer_turn * 180.0 / M_PI, false} {}

const std::vector<double>& member_rays::parcel(int set) {
  if (!m_parcel[set]) {
    m_parcel[set].emplace();
    if (set == 0) {
      cast_rays({&m_member.shape}, m_origin, m_n, *m_parcel[set]);
    } else {
      const geom::local_shape turned = place(m_member.shape, m_back);
      cast_rays({&turned}, m_origin, m_n, *m_parcel[set]);
    }
  }
  return *m_parcel[set];
}

const std::vector<double>& member_rays::buildings(int set) {
  if (!m_buildings[set]) {
    m_buildings[set].emplace();
    std::vector<geom::local_shape> turned;
    if (set == 1)
      for (const auto& b : m_member.building_shapes) turned.push_back(place(b, m_back));
    cast_rays(pointers(set == 0 ? m_member.building_shapes : turned), m_origin, m_n, *m_buildings[set]);
  }
  return *m_buildings[set];
}

namespace {

double shape_error_of(const geom::structure& word, const similarity::prepared& pw, member_rays& member, const similarity::prepared& pm,
                      const similarity::comparison& c, const similarity::compare_options& o) {
  const auto n = static_cast<std::size_t>(pm.sig->samples);
  const geom::point origin = pm.sig->centroid;
  const placement at{pw.sig->centroid, origin, c.rotation_deg, c.mirrored};
  const bool buildings = !(pw.building_spectrum.empty() && pm.building_spectrum.empty());
  // The word's shapes placed on the member.
  std::vector<geom::local_shape> placed{place(word.shape, at)};
  if (buildings)
    for (const auto& b : word.building_shapes) placed.push_back(place(b, at));
  // Safe per thread: refilled on every call before they are read, no state across calls.
  thread_local std::vector<double> theirs;
  thread_local std::vector<float> parcel, building;
  // As boundary_signature keeps them: single-precision rays.
  auto residual = [&](const std::vector<double>& mine, std::vector<float>& out) {
    out.resize(n);
    for (std::size_t j = 0; j < n; ++j) out[j] = static_cast<float>(mine[j]) - static_cast<float>(theirs[j]);
  };
  auto error_on_rays = [&](int set) {
    const std::vector<const geom::local_shape*> shapes = pointers(placed);
    cast_rays({shapes.front()}, origin, n, theirs);
    residual(member.parcel(set), parcel);
    if (buildings) {
      cast_rays({shapes.begin() + 1, shapes.end()}, origin, n, theirs);
      residual(member.buildings(set), building);
    }
    return similarity::error_of_residuals(pw, pm, c, o, parcel, buildings ? std::span<const float>(building) : std::span<const float>());
  };
  // The layer's rays, where they differ from the local frame's.
  if (!layer_rays_differ(member.layer_turn())) return error_on_rays(0);
  for (auto& shape : placed) shape = place(shape, member.back());
  return error_on_rays(1);
}

}  // namespace

double shape_error(const geom::structure& word, const similarity::prepared& pw, const geom::structure& member, const similarity::prepared& pm,
                   const similarity::comparison& c, const similarity::compare_options& o, double layer_turn) {
  member_rays rays(member, pm, layer_turn);
  return shape_error_of(word, pw, rays, pm, c, o);
}

double snapped_rotation(const geom::structure& word, const similarity::prepared& pw, const geom::structure& member, const similarity::prepared& pm,
                        const similarity::comparison& c) {
  const geom::point origin = pm.sig->centroid;
  // The vertices of a shape about the member's centroid (each ring's closing point once).
  auto vertices = [&](const geom::local_shape& shape) {
    std::vector<geom::point> out;
    for_each_ring(shape, [&](const std::vector<geom::point>& ring) {
      for (std::size_t i = 0; i + 1 < ring.size(); ++i) out.push_back({ring[i].x - origin.x, ring[i].y - origin.y});
    });
    return out;
  };
  const std::vector<geom::point> target = vertices(member.shape);
  std::vector<geom::point> moving = vertices(place(word.shape, {pw.sig->centroid, origin, c.rotation_deg, c.mirrored}));
  if (target.empty() || moving.empty()) return c.rotation_deg;
  double turned = 0;
  for (int round = 0; round < 3; ++round) {
    double cross = 0, dot = 0;
    for (const auto& p : moving) {
      const geom::point* nearest = &target.front();
      double best = std::numeric_limits<double>::infinity();
      for (const auto& q : target) {
        const double d = (q.x - p.x) * (q.x - p.x) + (q.y - p.y) * (q.y - p.y);
        if (d < best) { best = d; nearest = &q; }
      }
      cross += p.x * nearest->y - p.y * nearest->x;
      dot += p.x * nearest->x + p.y * nearest->y;
    }
    const double step = std::atan2(cross, dot);
    if (!std::isfinite(step)) break;
    turned += step;
    const double cs = std::cos(step), sn = std::sin(step);
    for (auto& p : moving) p = {cs * p.x - sn * p.y, sn * p.x + cs * p.y};
    if (std::abs(step) < 1e-12) break;
  }
  return std::fmod(c.rotation_deg + turned * 180.0 / M_PI + 720.0, 360.0);
}

similarity::comparison held_alignment(const geom::structure& word, const similarity::prepared& pw, const geom::structure& member,
                                      const similarity::prepared& pm, const similarity::comparison& found, const similarity::compare_options& o,
                                      double layer_turn, double eps, bool turns) {
  member_rays rays(member, pm, layer_turn);
  return held_alignment(word, pw, rays, pm, found, o, eps, turns);
}

similarity::comparison held_alignment(const geom::structure& word, const similarity::prepared& pw, member_rays& rays,
                                      const similarity::prepared& pm, const similarity::comparison& found, const similarity::compare_options& o,
                                      double eps, bool turns) {
  const geom::structure& member = rays.member();
  auto turned_to = [&](double rotation_deg) {
    similarity::comparison c = found;  // the shape error reads its distance: it is replaced after
    c.rotation_deg = rotation_deg;
    c.distance = shape_error_of(word, pw, rays, pm, c, o);
    return c;
  };
  const similarity::comparison at_found = turned_to(found.rotation_deg);
  if (at_found.distance <= eps || found.image_term) return at_found;
  // The spectra's best angle can sit a little off the shapes' own, and near a radial edge that
  // little moves a ray by metres: on the 10 000 tiled city, pairs at up to 23 m at the
  // spectra's angle came within eps at the vertices'.
  const similarity::comparison snapped = turned_to(snapped_rotation(word, pw, member, pm, found));
  const similarity::comparison& better = snapped.distance < at_found.distance ? snapped : at_found;
  if (snapped.distance <= eps || !turns || !(at_found.distance <= turn_reach * eps)) return better;
  for (int step = 1; step <= 40; ++step)
    for (const double sign : {1.0, -1.0}) {
      const similarity::comparison turned = turned_to(std::fmod(found.rotation_deg + sign * 0.025 * step + 360.0, 360.0));
      if (turned.distance <= eps) return turned;
    }
  return better;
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
