#include "similarity/signature.hpp"

#include <algorithm>
#include <cmath>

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

double farthest_crossing(const geom::local_shape& shape, geom::point origin, double theta) {
  const double dx = std::cos(theta), dy = std::sin(theta);
  double farthest = 0;
  for_each_ring(shape, [&](const std::vector<geom::point>& ring, bool) {
    for (std::size_t i = 0; i + 1 < ring.size(); ++i) {
      // Solve origin + t (dx, dy) = p + u (q - p), t >= 0, 0 <= u <= 1.
      const double px = ring[i].x - origin.x, py = ring[i].y - origin.y;
      const double ex = ring[i + 1].x - ring[i].x, ey = ring[i + 1].y - ring[i].y;
      const double denom = dx * ey - dy * ex;
      if (denom == 0) continue;  // parallel to the ray
      const double t = (px * ey - py * ex) / denom;
      const double u = (px * dy - py * dx) / denom;
      if (t >= 0 && u >= 0 && u <= 1) farthest = std::max(farthest, t);
    }
  });
  return farthest;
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
  double sum = 0;
  for (std::size_t j = 0; j < n; ++j) {
    const double theta = 2 * M_PI * static_cast<double>(j) / static_cast<double>(n);
    const double r = farthest_crossing(s.shape, sig.centroid, theta);
    sig.parcel_radius[j] = static_cast<float>(r);
    sum += r;
    // A building-only structure is its own shape: its building channel would repeat it.
    double b = 0;
    if (s.source != "buildings")
      for (const auto& building : s.building_shapes) b = std::max(b, farthest_crossing(building, sig.centroid, theta));
    sig.building_radius[j] = static_cast<float>(b);
  }
  sig.mean_radius = sum / static_cast<double>(n);
  return sig;
}

void release_rays(signature& sig) {
  std::vector<float>().swap(sig.parcel_radius);
  std::vector<float>().swap(sig.building_radius);
}

}  // namespace urbandict::similarity
