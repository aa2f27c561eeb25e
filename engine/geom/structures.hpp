#pragma once
// From features to structures: a structure is a parcel with the buildings on it, or several
// parcels joined by a building that spans them (the paper's section 5), or, with no parcel
// layer, one building. Features that cannot be used are returned with a reason, never dropped.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/progress.hpp"
#include "geom/geos.hpp"
#include "geom/metric_frame.hpp"
#include "io/vector_source.hpp"

namespace urbandict::geom {

// The largest building height taken from a height or floors field, in metres: above it a
// building is rejected (height_out_of_range). The tallest building standing is 828 m.
inline constexpr double max_height_m = 1000.0;

struct rejected_feature {
  std::string source;              // "parcels" or "buildings"
  std::int64_t fid = 0;
  std::string reason;              // a code of rejected.reason in schemas/v1/layers.json
  std::string detail;
  std::vector<unsigned char> wkb;  // the geometry as read, when there was one
};

// The order assemble() lists rejections in: parcels first, then buildings, each by FID.
inline bool rejected_before(const rejected_feature& a, const rejected_feature& b) {
  return a.source != b.source ? a.source > b.source : a.fid < b.fid;
}

struct structure {
  std::int64_t id = 0;             // 1..N in the order of source_fid
  std::string source;              // "parcels" or "buildings"
  std::int64_t source_fid = 0;     // lowest FID of the features it is made of
  std::vector<std::int64_t> parcel_fids;
  std::vector<std::int64_t> building_fids;
  geometry_ptr geometry;           // MultiPolygon in the layer's CRS; null once stowed
  std::vector<unsigned char> stowed_wkb;  // the same geometry as 2D WKB, once stow_geometries() released it
  double area_m2 = 0;
  double perimeter_m = 0;
  double building_area_m2 = 0;
  std::optional<double> height_m;      // area-weighted mean over buildings with a height
  std::optional<double> max_height_m;
  std::optional<double> scale_factor;  // the projection's linear scale at the centroid
  point origin_lonlat;             // centre of the local frame: the centroid, in degrees
  local_shape shape;               // the structure in metres of its local frame
  std::vector<local_shape> building_shapes;  // its buildings, same frame and order as building_fids
};

struct assembly_options {
  double min_area_m2 = 1.0;
  double building_share_min = 0.1;
  double height_per_unit = 1.0;    // metres per unit of the buildings' numeric field
  // A partition of a partitioned build reads its features with a margin around them: given,
  // only the features it owns are counted and rejected, and only the structures whose
  // source_fid it owns are made (the others are the margin's, joined as usual).
  std::function<bool(const std::string& source, std::int64_t fid)> owned;
  bool owns(const std::string& source, std::int64_t fid) const { return !owned || owned(source, fid); }
};

struct assembly {
  std::vector<structure> structures;
  std::vector<rejected_feature> rejected;
  std::int64_t parcels_accepted = 0, parcels_repaired = 0;
  std::int64_t buildings_accepted = 0;  // on a structure (repaired ones included)
  std::int64_t buildings_repaired = 0, buildings_on_no_parcel = 0;
  std::int64_t heights_with_value = 0, heights_missing = 0;
};

// `frame` is that of the parcels' CRS (the buildings' when there are no parcels); buildings
// arrive already transformed into it. Either layer may be null, not both.
assembly assemble(const geos_context& geos, const metric_frame& frame, const io::vector_layer* parcels,
                  const io::vector_layer* buildings, const assembly_options& options, const progress& progress);

// One structure from geometries that are already usable (repaired polygons in the frame's CRS,
// e.g. a word and its buildings read back from a result), laid out in metres exactly as
// assemble() lays out a structure: same centroid, same local frame, buildings in the given
// order. Null when PROJ cannot place a geometry on the Earth.
std::optional<structure> structure_from(const geos_context& geos, const metric_frame& frame, geometry_ptr geometry,
                                        const std::vector<const GEOSGeometry*>& buildings);

// From its signature and adjacency on, a build reads a structure's geometry only to write it
// (its rows, its word's, its site's hull) and for its instance's centroid: each structure's
// GEOS geometry is kept as its WKB from then on, less than half its size, and released. The
// geometry read back is the same to the bit (WKB holds the doubles as they are).
void stow_geometries(const geos_context& geos, std::vector<structure>& structures);

// The structure's geometry as 2D WKB, stowed or not.
std::vector<unsigned char> geometry_wkb(const geos_context& geos, const structure& s);
// The structure's GEOS geometry: its own while it holds one, else parsed from its WKB into
// `parsed` (owned by the caller, so valid while `parsed` is). Null when it has neither.
const GEOSGeometry* geometry_of(const geos_context& geos, const structure& s, geometry_ptr& parsed);
// A copy of the structure's GEOS geometry for the caller to own, made by `geos`.
geometry_ptr geometry_copy(const geos_context& geos, const structure& s);

// layer_axis_turn at each structure's origin, on every core (a PROJ context per thread).
std::vector<double> layer_axis_turns(const metric_frame& frame, const std::vector<structure>& structures, const progress& progress);

}  // namespace urbandict::geom
