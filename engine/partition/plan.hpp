#pragma once
// The partitions of a partitioned build (build --partition-size N): a k-d split of the
// structures' centroids into spatial cells of about N, each read on its own through an OGR
// spatial filter. A feature belongs to the cell its centroid falls in; a structure to the cell
// of its lowest parcel (its source_fid), so every structure, feature and rejection is made and
// counted by exactly one partition. Each partition's read window is the envelope of what it owns
// grown by a margin: twice the largest building's extent, so the parcels a building joins to an
// owned parcel are read with it.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/progress.hpp"
#include "io/vector_source.hpp"
#include "request/request.hpp"

namespace urbandict::partition {

// Which partition owns each feature of one layer, by FID.
class owners {
public:
  void add(std::int64_t fid, std::uint32_t partition) { m_owner.emplace_back(fid, partition); }
  void seal();  // sorts by FID: after every add, before owner()
  // The partition owning `fid`; partition 0 for a FID the plan never saw.
  std::uint32_t owner(std::int64_t fid) const;
  std::size_t size() const { return m_owner.size(); }
  const std::vector<std::pair<std::int64_t, std::uint32_t>>& entries() const { return m_owner; }  // by FID once sealed

private:
  std::vector<std::pair<std::int64_t, std::uint32_t>> m_owner;
};

struct plan {
  std::vector<io::window> reads;                 // per partition, in the frame layer's CRS
  std::vector<std::size_t> frame_features;       // per partition, the frame layer's features it owns
  // Features without a usable geometry (none, or it cannot be transformed): no spatial filter
  // finds them, so partition 0 reads them by FID and rejects them.
  std::vector<std::int64_t> frame_unplaced, buildings_unplaced;
  owners frame_owner, building_owner;            // building_owner: empty without a parcel layer
  std::string frame_role;                        // "parcels", or "buildings" without parcels
  double margin = 0;                             // the read windows' margin, in the frame's CRS units
  // The layers as read (their CRS and files, fingerprinted once for the run; no features) and
  // how many features each has.
  std::optional<io::vector_layer> parcels, buildings;
  std::size_t parcel_features = 0, building_features = 0;
  // The frame layer's centroids, in its CRS, for the sites' plane (the caller may free them).
  std::vector<std::pair<double, double>> centroids;

  std::size_t partitions() const { return reads.size(); }
  bool owns(std::uint32_t partition, const std::string& source, std::int64_t fid) const {
    return (source == frame_role ? frame_owner : building_owner).owner(fid) == partition;
  }
};

// Reads the layers' centroids (no attributes are kept; the buildings' in the parcels' CRS) and
// splits them into partitions of at most `size` frame features (at least size / 2 where there
// are more). Deterministic: ties break by FID.
plan make_plan(const request::inputs& in, std::size_t size, const progress& progress);

}  // namespace urbandict::partition
