#include "partition/plan.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <ogr_geometry.h>

namespace urbandict::partition {
namespace {

struct feature_point {
  std::int64_t fid = 0;
  double x = 0, y = 0;  // the centroid (the envelope's centre where GEOS finds none)
  io::window envelope;
};

// Every feature of a layer as its centroid and envelope; `unplaced` gets those without one.
std::vector<feature_point> points_of(const std::string& role, const request::vector_source& source, const request::inputs& in,
                                     const io::crs_description* target, std::optional<io::vector_layer>& layer,
                                     std::vector<std::int64_t>& unplaced, const progress& progress) {
  std::vector<feature_point> points;
  io::read_options options;
  options.assume_crs = in.assume_crs;
  options.target = target;
  options.each = [&](std::int64_t fid, const OGRGeometry* g) {
    if (g == nullptr || g->IsEmpty()) {
      unplaced.push_back(fid);
      return;
    }
    OGREnvelope e;
    g->getEnvelope(&e);
    if (!std::isfinite(e.MinX) || !std::isfinite(e.MinY) || !std::isfinite(e.MaxX) || !std::isfinite(e.MaxY)) {
      unplaced.push_back(fid);
      return;
    }
    feature_point p{fid, 0.5 * (e.MinX + e.MaxX), 0.5 * (e.MinY + e.MaxY), {e.MinX, e.MinY, e.MaxX, e.MaxY}};
    OGRPoint c;
    if (g->Centroid(&c) == OGRERR_NONE && !c.IsEmpty() && std::isfinite(c.getX()) && std::isfinite(c.getY())) {
      p.x = c.getX();
      p.y = c.getY();
    }
    points.push_back(p);
  };
  layer = io::read_vector_layer(role, source, options, progress);
  return points;
}

// The point's coordinate on an axis, ties broken by FID: the order the split cuts.
bool before(const feature_point& a, const feature_point& b, int axis) {
  const double u = axis == 0 ? a.x : a.y, v = axis == 0 ? b.x : b.y;
  return u < v || (u == v && a.fid < b.fid);
}

// A node of the k-d split: a leaf is a partition; an inner node sends a point below `split`
// (on `axis`, ties by FID) to `low`, the others to `high`.
struct split_node {
  int axis = -1;  // -1: a leaf
  feature_point split;
  std::size_t low = 0, high = 0;
  std::uint32_t partition = 0;
};

std::size_t split(std::vector<feature_point>& points, std::size_t from, std::size_t to, std::size_t size, std::vector<split_node>& nodes,
                  std::vector<std::pair<std::size_t, std::size_t>>& leaves) {
  const std::size_t at = nodes.size();
  nodes.emplace_back();
  if (to - from <= size) {
    nodes[at].partition = static_cast<std::uint32_t>(leaves.size());
    leaves.emplace_back(from, to);
    return at;
  }
  double min_x = std::numeric_limits<double>::infinity(), max_x = -min_x, min_y = min_x, max_y = -min_x;
  for (std::size_t i = from; i < to; ++i) {
    min_x = std::min(min_x, points[i].x);
    max_x = std::max(max_x, points[i].x);
    min_y = std::min(min_y, points[i].y);
    max_y = std::max(max_y, points[i].y);
  }
  const int axis = max_x - min_x >= max_y - min_y ? 0 : 1;
  const std::size_t middle = from + (to - from) / 2;
  std::nth_element(points.begin() + static_cast<std::ptrdiff_t>(from), points.begin() + static_cast<std::ptrdiff_t>(middle),
                   points.begin() + static_cast<std::ptrdiff_t>(to), [axis](const feature_point& a, const feature_point& b) { return before(a, b, axis); });
  const feature_point median = points[middle];
  const std::size_t low = split(points, from, middle, size, nodes, leaves);
  const std::size_t high = split(points, middle, to, size, nodes, leaves);
  nodes[at].axis = axis;
  nodes[at].split = median;
  nodes[at].low = low;
  nodes[at].high = high;
  return at;
}

std::uint32_t locate(const std::vector<split_node>& nodes, const feature_point& p) {
  std::size_t at = 0;
  while (nodes[at].axis >= 0) at = before(p, nodes[at].split, nodes[at].axis) ? nodes[at].low : nodes[at].high;
  return nodes[at].partition;
}

void grow(io::window& w, const io::window& by) {
  w.min_x = std::min(w.min_x, by.min_x);
  w.min_y = std::min(w.min_y, by.min_y);
  w.max_x = std::max(w.max_x, by.max_x);
  w.max_y = std::max(w.max_y, by.max_y);
}

}  // namespace

void owners::seal() { std::sort(m_owner.begin(), m_owner.end()); }

std::uint32_t owners::owner(std::int64_t fid) const {
  const auto it = std::lower_bound(m_owner.begin(), m_owner.end(), std::make_pair(fid, std::uint32_t{0}));
  return it != m_owner.end() && it->first == fid ? it->second : 0;
}

plan make_plan(const request::inputs& in, std::size_t size, const progress& progress) {
  plan out;
  const bool with_parcels = in.parcels.has_value();
  out.frame_role = with_parcels ? "parcels" : "buildings";
  std::optional<io::vector_layer>& frame_layer = with_parcels ? out.parcels : out.buildings;
  std::vector<feature_point> frame = points_of(out.frame_role, with_parcels ? *in.parcels : *in.buildings, in, nullptr, frame_layer,
                                               out.frame_unplaced, progress.sub(0.0, with_parcels && in.buildings ? 0.5 : 0.9));
  std::vector<feature_point> buildings;
  if (with_parcels && in.buildings)
    buildings = points_of("buildings", *in.buildings, in, &frame_layer->crs, out.buildings, out.buildings_unplaced, progress.sub(0.5, 0.9));
  (with_parcels ? out.parcel_features : out.building_features) = frame.size() + out.frame_unplaced.size();
  if (with_parcels) out.building_features = buildings.size() + out.buildings_unplaced.size();
  out.centroids.reserve(frame.size());
  for (const auto& p : frame) out.centroids.emplace_back(p.x, p.y);

  std::vector<split_node> nodes;
  std::vector<std::pair<std::size_t, std::size_t>> leaves;
  split(frame, 0, frame.size(), std::max<std::size_t>(size, 1), nodes, leaves);
  const double empty = std::numeric_limits<double>::infinity();
  out.reads.assign(leaves.size(), io::window{empty, empty, -empty, -empty});
  out.frame_features.assign(leaves.size(), 0);
  for (std::size_t k = 0; k < leaves.size(); ++k)
    for (std::size_t i = leaves[k].first; i < leaves[k].second; ++i) {
      out.frame_owner.add(frame[i].fid, static_cast<std::uint32_t>(k));
      grow(out.reads[k], frame[i].envelope);
      ++out.frame_features[k];
    }
  // The margin: a building may join an owned parcel to one beyond the owned envelope, as far
  // as the building reaches; twice that leaves room for the parcels it joins.
  double largest = 0;
  for (const auto& b : buildings) {
    largest = std::max({largest, b.envelope.max_x - b.envelope.min_x, b.envelope.max_y - b.envelope.min_y});
    const std::uint32_t k = locate(nodes, b);
    out.building_owner.add(b.fid, k);
    grow(out.reads[k], b.envelope);
  }
  out.margin = 2 * largest;
  for (auto& w : out.reads) {
    w.min_x -= out.margin;
    w.min_y -= out.margin;
    w.max_x += out.margin;
    w.max_y += out.margin;
  }
  // What no window finds is partition 0's to reject.
  for (const std::int64_t fid : out.frame_unplaced) out.frame_owner.add(fid, 0);
  for (const std::int64_t fid : out.buildings_unplaced) out.building_owner.add(fid, 0);
  out.frame_owner.seal();
  out.building_owner.seal();
  progress.report(1.0, "planned " + std::to_string(out.partitions()) + " partitions");
  return out;
}

}  // namespace urbandict::partition
