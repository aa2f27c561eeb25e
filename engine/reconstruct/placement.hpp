#pragma once
// Putting a word onto a structure: the word's shapes, in metres of the word's own local frame,
// are moved so its centroid sits on the structure's centroid, mirrored and rotated as the
// alignment says, in the structure's local metric frame; only then are they taken back to
// longitude/latitude and into the layer's CRS. Rotating lon/lat or Web-Mercator coordinates
// directly would be wrong by metres (their units are not the same length in every direction).
#include <optional>
#include <vector>

#include "geom/geos.hpp"
#include "geom/metric_frame.hpp"

namespace urbandict::reconstruct {

// How a word is laid onto a structure, in the convention of similarity::compare(word, structure):
// mirror y -> -y about the word's centroid (when mirrored), then rotate counter-clockwise by
// rotation_deg, then translate the centroid onto the structure's.
struct placement {
  geom::point word_centroid;       // in the word's local frame, metres
  geom::point target_centroid;     // in the structure's local frame, metres
  double rotation_deg = 0;
  bool mirrored = false;
};

geom::local_shape place(const geom::local_shape& word_shape, const placement& p);

// A local shape as a GEOS MultiPolygon in the same metres (for IoU and Hausdorff).
geom::geometry_ptr local_geometry(const geom::geos_context& geos, const geom::local_shape& shape);

struct fit {
  double iou = 0;           // area of intersection / area of union, in ground metres
  double hausdorff_m = 0;   // symmetric Hausdorff distance of the boundaries (densified)
};

// How well `placed` covers `original` (both in the same local frame). Null when GEOS fails on
// the overlay (the caller reports the pair instead of writing a number it does not have).
std::optional<fit> measure_fit(const geom::geos_context& geos, const geom::local_shape& original, const geom::local_shape& placed);

// The symmetric Hausdorff distance of the two shapes' boundaries, densified as GEOS's
// GEOSHausdorffDistanceDensify_r(fraction 0.25) densifies them: the same points and the same
// maximum, found without measuring every point against every segment. Null if either has no ring.
std::optional<double> hausdorff_distance(const geom::local_shape& a, const geom::local_shape& b);

// The area of intersection over union only (cheaper: no Hausdorff), or null on a GEOS failure.
std::optional<double> iou(const geom::geos_context& geos, const geom::local_shape& original, const geom::local_shape& placed);

// A local shape (frame centred at origin_lonlat) as 2D WKB MultiPolygon in the layer's CRS;
// empty if PROJ cannot take it there.
std::vector<unsigned char> layer_wkb(const geom::geos_context& geos, const geom::metric_frame& frame, const geom::local_shape& shape,
                                     geom::point origin_lonlat);

}  // namespace urbandict::reconstruct
