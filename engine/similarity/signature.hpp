#pragma once
// Boundary signatures (the paper's section 3.3): around a structure's centroid, in ground
// metres, the radial function r(theta_k) of its parcel boundary on K regular angles, taking the
// farthest boundary crossing on each ray so L-, U- and C-shapes, holes and multipolygons all
// give a full signature; and a second channel, the buildings' farthest crossings measured from
// the same centroid, so where a building stands on its lot counts.
#include <cstdint>
#include <optional>
#include <vector>

#include "geom/metric_frame.hpp"
#include "geom/structures.hpp"

namespace urbandict::similarity {

// The rays are cast `oversample` times more densely than the K angles of the rotation search:
// the search runs on K angles, the refinement to a continuous angle and the distance itself on
// all N = K x oversample rays, so a rotation between two of the K steps still lines corners up.
struct signature {
  std::int64_t structure_id = 0;
  int angles = 0;                      // K, the angles of the rotation search
  int samples = 0;                     // N = K x oversample; ray j at theta = 2 pi j / N, counter-clockwise from east
  std::vector<float> parcel_radius;    // N values, metres
  std::vector<float> building_radius;  // N values, metres; 0 where a ray meets no building
  std::optional<double> height_m;
  double mean_radius = 0;              // mean of parcel_radius, metres
  double max_radius = 0;               // largest of parcel_radius, metres (0 without rays); kept by release_rays
  geom::point centroid;                // area centroid in the structure's local frame
};

// The area centroid of a local shape (holes subtracted).
geom::point area_centroid(const geom::local_shape& shape);

// Distance from `origin` to the farthest crossing of the ray at angle theta with any edge of
// the shape's rings, or 0 if the ray meets none.
double farthest_crossing(const geom::local_shape& shape, geom::point origin, double theta);

// farthest_crossing for each of the n rays at angles 2 pi j / n, j = 0..n-1, into out (size n),
// to the bit: each edge is tested only against the rays that can meet it (those within its
// angular span as seen from the origin, and one more on either side), not against all n.
void farthest_crossings(const geom::local_shape& shape, geom::point origin, std::size_t n, std::vector<double>& out);

// Frees the rays of a signature whose prepare()d spectra are all that is read from now on
// (compare(), spectral_lower_bound() and sampled_error() read no rays).
void release_rays(signature& sig);

// The signature of a structure with K angles (K even, >= 8) and N = K x oversample rays.
signature boundary_signature(const geom::structure& s, int angles, int oversample = 8);

}  // namespace urbandict::similarity
