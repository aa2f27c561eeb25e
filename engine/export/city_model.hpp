#pragma once
// The reconstructed city as 3D exports need it, read from a build's result: one template per
// word (its buildings as footprints, in metres of the export CRS around the word's parcel
// centroid, with the word's height) and one placement per structure (the 2D similarity that
// lays the template onto the structure in the export CRS).
//
// Each placement is derived in the export CRS itself, not copied from rotation_deg: a
// rotation measured in a structure's local frame differs from one in a projected grid by the
// grid convergence, which varies across a city (and a CRS's scale varies too). The instance's
// parcel in the result is its word's parcel laid by the engine, vertex for vertex, so the
// similarity that best maps the word's parcel onto it (least squares, mirror as the instance
// says) is the placement; its residual is reported. The buildings then land on the result's
// instance_buildings within the residual (the tests check it with real readers).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/progress.hpp"
#include "geom/metric_frame.hpp"

class OGRGeometry;

namespace urbandict::exporting {

// A polygon in the export CRS: rings open (no repeated closing point), the exterior
// counter-clockwise, holes clockwise (seen from above).
struct footprint {
  std::vector<std::vector<geom::point>> rings;
};

struct word_template {
  std::int64_t word_id = 0;
  std::int64_t structure_id = 0;
  geom::point origin;                   // the word's parcel centroid in the export CRS
  double height_m = 0;                  // the word's height, or the default height
  bool height_defaulted = false;
  std::vector<footprint> buildings;     // relative to origin
  std::vector<std::int64_t> building_fids;
  std::vector<geom::point> parcel;      // the word's parcel, every vertex in vertices_of's order, relative to origin
};

// x' = a x + b y + tx, y' = c x + d y + ty: a rotation and uniform scale, with a mirror when
// the determinant is negative.
struct similarity2 {
  double a = 1, b = 0, c = 0, d = 1, tx = 0, ty = 0;
  geom::point apply(geom::point p) const { return {a * p.x + b * p.y + tx, c * p.x + d * p.y + ty}; }
  bool mirrored() const { return a * d - b * c < 0; }
  similarity2 inverse() const;
  double scale() const;
  double rotation_deg() const;  // of the rotation part (after the mirror y -> -y when mirrored)
};

struct placed_instance {
  std::int64_t structure_id = 0;
  std::int64_t word_id = 0;
  std::size_t word = 0;                 // index into city_model::words
  similarity2 transform;                // template coordinates -> export CRS
  double residual_m = 0;                // largest distance of a fitted parcel vertex from the instance's
};

struct export_crs {
  std::string wkt;
  std::string name;
  std::string authority;                // "EPSG:32628"
  std::string uri;                      // "https://www.opengis.net/def/crs/EPSG/0/32628"
  bool from_result = false;
  std::string reason;                   // why this CRS, in words
};

struct city_model {
  export_crs crs;
  std::vector<word_template> words;      // only words that can be drawn (buildings and a height)
  std::vector<placed_instance> instances;
  std::int64_t structures = 0;           // instances in the result
  std::int64_t skipped_no_buildings = 0; // structures whose word has no buildings
  std::int64_t skipped_no_height = 0;    // structures whose word has no height and no default was given
  std::int64_t words_in_result = 0;
  std::int64_t words_defaulted = 0;      // words drawn with the default height
  double max_residual_m = 0;
  double max_scale_deviation = 0;        // largest |scale - 1| of a placement
  double max_grid_rotation_difference_deg = 0;  // largest |grid rotation - rotation_deg| (the convergence)
};

// The rings of a (multi)polygon as open rings (no repeated closing point), each polygon's
// exterior first; other geometry types give nothing.
std::vector<std::vector<std::vector<geom::point>>> polygons_of(const OGRGeometry& g);
// Every vertex in order, for a vertex-for-vertex fit.
std::vector<geom::point> vertices_of(const OGRGeometry& g);
// The similarity (with a mirror y -> -y first when `mirrored`) that maps `from` onto `to` in
// least squares: the closed form of the 2D Procrustes problem. `residual`: the largest
// distance of a mapped point from its partner.
similarity2 fit_similarity(const std::vector<geom::point>& from, const std::vector<geom::point>& to, bool mirrored, double& residual);

// The export CRS for a layer CRS (WKT) whose data lie around `centre` (in that CRS): the CRS
// itself when it is projected in metres with a scale within 0.1 % of true there, else the
// UTM zone (WGS 84) of the centre, built by PROJ from its EPSG code.
export_crs choose_export_crs(const std::string& layer_wkt, geom::point centre);

// Reads the result and derives the templates and placements. default_height_m > 0 is given to
// words without a height; 0 skips them. Throws urbandict::error naming the file and feature.
city_model read_city_model(const std::string& result_path, double default_height_m, const progress& progress);

}  // namespace urbandict::exporting
