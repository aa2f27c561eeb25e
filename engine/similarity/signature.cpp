#include "similarity/signature.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <memory>

namespace urbandict::similarity {
namespace {

// Twice the signed area and the area-weighted sums of one closed ring.
struct ring_moments {
  double twice_area = 0, mx = 0, my = 0;
};

ring_moments moments(const std::vector<geom::point>& ring) {
  ring_moments m;
  for (std::size_t i = 0; i + 1 < ring.size(); ++i) {
    const double cross = ring[i].x * ring[i + 1].y - ring[i + 1].x * ring[i].y;
    m.twice_area += cross;
    m.mx += (ring[i].x + ring[i + 1].x) * cross;
    m.my += (ring[i].y + ring[i + 1].y) * cross;
  }
  return m;
}

template <class Fn>
void for_each_ring(const geom::local_shape& shape, Fn&& fn) {
  for (const auto& polygon : shape) {
    fn(polygon.shell, true);
    for (const auto& hole : polygon.holes) fn(hole, false);
  }
}

}  // namespace

geom::point area_centroid(const geom::local_shape& shape) {
  double area = 0, mx = 0, my = 0;
  for_each_ring(shape, [&](const std::vector<geom::point>& ring, bool shell) {
    const ring_moments m = moments(ring);
    // Orientation-free: shells add, holes subtract, whichever way their rings turn.
    const double sign = (m.twice_area >= 0 ? 1.0 : -1.0) * (shell ? 1.0 : -1.0);
    area += sign * m.twice_area / 2;
    mx += sign * m.mx;
    my += sign * m.my;
  });
  if (!(std::abs(area) > 0)) return {};
  return {mx / (6 * area), my / (6 * area)};
}

namespace {

// The rays' directions, the same values farthest_crossing computes from theta = 2 pi j / n.
struct ray_directions {
  std::vector<double> dx, dy;
  explicit ray_directions(std::size_t n) : dx(n), dy(n) {
    for (std::size_t j = 0; j < n; ++j) {
      const double theta = 2 * M_PI * static_cast<double>(j) / static_cast<double>(n);
      dx[j] = std::cos(theta);
      dy[j] = std::sin(theta);
    }
  }
};

const ray_directions& directions_for(std::size_t n) {
  thread_local std::unique_ptr<ray_directions> table;
  if (!table || table->dx.size() != n) table = std::make_unique<ray_directions>(n);
  return *table;
}

// Where the ray from the origin along (dx, dy) meets the edge origin + p .. origin + p + e
// (t >= 0 along the ray, 0 <= u <= 1 along the edge), or -1 where it does not.
inline double crossing(double dx, double dy, double px, double py, double ex, double ey) {
  const double denom = dx * ey - dy * ex;
  if (denom == 0) return -1;  // parallel to the ray
  const double t = (px * ey - py * ex) / denom;
  const double u = (px * dy - py * dx) / denom;
  return t >= 0 && u >= 0 && u <= 1 ? t : -1;
}

}  // namespace

double farthest_crossing(const geom::local_shape& shape, geom::point origin, double theta) {
  const double dx = std::cos(theta), dy = std::sin(theta);
  double farthest = 0;
  for_each_ring(shape, [&](const std::vector<geom::point>& ring, bool) {
    for (std::size_t i = 0; i + 1 < ring.size(); ++i) {
      // Solve origin + t (dx, dy) = p + u (q - p), t >= 0, 0 <= u <= 1.
      const double px = ring[i].x - origin.x, py = ring[i].y - origin.y;
      const double ex = ring[i + 1].x - ring[i].x, ey = ring[i + 1].y - ring[i].y;
      farthest = std::max(farthest, crossing(dx, dy, px, py, ex, ey));
    }
  });
  return farthest;
}

void farthest_crossings(const geom::local_shape& shape, geom::point origin, std::size_t n, std::vector<double>& out) {
  out.assign(n, 0.0);
  if (n == 0) return;
  const ray_directions& rays = directions_for(n);
  const double rays_per_radian = static_cast<double>(n) / (2 * M_PI);
  const auto count = static_cast<std::ptrdiff_t>(n);
  for_each_ring(shape, [&](const std::vector<geom::point>& ring, bool) {
    for (std::size_t i = 0; i + 1 < ring.size(); ++i) {
      const double px = ring[i].x - origin.x, py = ring[i].y - origin.y;
      const double qx = ring[i + 1].x - origin.x, qy = ring[i + 1].y - origin.y;
      const double ex = ring[i + 1].x - ring[i].x, ey = ring[i + 1].y - ring[i].y;  // as farthest_crossing rounds it
      auto test = [&](std::size_t j) { out[j] = std::max(out[j], crossing(rays.dx[j], rays.dy[j], px, py, ex, ey)); };
      // The edge's angular span from the origin, the short way round (an edge that does not
      // pass through the origin spans less than pi), in rays, widened by one on either side:
      // far more than the rounding of atan2, so no ray that meets the edge is left out.
      const double from = std::atan2(py, px), span = std::remainder(std::atan2(qy, qx) - from, 2 * M_PI);
      const double lo = std::min(from, from + span) * rays_per_radian, hi = std::max(from, from + span) * rays_per_radian;
      const auto first = static_cast<std::ptrdiff_t>(std::floor(lo)) - 1, last = static_cast<std::ptrdiff_t>(std::ceil(hi)) + 1;
      if ((px == 0 && py == 0) || (qx == 0 && qy == 0) || !(last - first < count / 2)) {
        for (std::size_t j = 0; j < n; ++j) test(j);  // an edge through or next to the origin
        continue;
      }
      for (std::ptrdiff_t j = first; j <= last; ++j) test(static_cast<std::size_t>(((j % count) + count) % count));
    }
  });
}

signature boundary_signature(const geom::structure& s, int angles, int oversample) {
  signature sig;
  sig.structure_id = s.id;
  sig.angles = angles;
  sig.samples = angles * oversample;
  sig.height_m = s.height_m;
  sig.centroid = area_centroid(s.shape);
  const auto n = static_cast<std::size_t>(sig.samples);
  sig.parcel_radius.resize(n);
  sig.building_radius.assign(n, 0.0f);
  std::vector<double> radius, building;
  farthest_crossings(s.shape, sig.centroid, n, radius);
  double sum = 0;
  for (std::size_t j = 0; j < n; ++j) {
    sig.parcel_radius[j] = static_cast<float>(radius[j]);
    sig.max_radius = std::max(sig.max_radius, static_cast<double>(sig.parcel_radius[j]));
    sum += radius[j];
  }
  // A building-only structure is its own shape: its building channel would repeat it.
  if (s.source != "buildings")
    for (const auto& b : s.building_shapes) {
      farthest_crossings(b, sig.centroid, n, building);
      for (std::size_t j = 0; j < n; ++j) sig.building_radius[j] = std::max(sig.building_radius[j], static_cast<float>(building[j]));
    }
  sig.mean_radius = sum / static_cast<double>(n);
  return sig;
}

void release_rays(signature& sig) {
  std::vector<float>().swap(sig.parcel_radius);
  std::vector<float>().swap(sig.building_radius);
}

}  // namespace urbandict::similarity
