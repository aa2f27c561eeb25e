#pragma once
// Reading a polygon layer from any OGR source, read-only, into plain values: per feature its
// FID, its geometry as 2D linear WKB (in the target CRS when one is given) and an optional
// numeric value (a height or floor count).
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/progress.hpp"
#include "io/crs.hpp"
#include "io/fingerprint.hpp"
#include "request/request.hpp"

class OGRGeometry;

namespace urbandict::io {

struct vector_feature {
  std::int64_t fid = 0;
  std::vector<unsigned char> wkb;        // empty: the feature has no geometry
  std::optional<double> value;           // the numeric field, when asked for and set
  std::string problem;                   // set when the geometry could not be read/transformed
};

struct vector_layer {
  std::string role;                      // "parcels" or "buildings", for messages
  std::string path;
  std::string layer;
  std::string driver;
  std::string geometry_type;
  crs_description crs;                   // the layer's own CRS
  std::vector<file_fingerprint> files;
  std::vector<vector_feature> features;
  bool curved_or_3d_flattened = false;
  bool shapefile_without_dbf = false;   // a Shapefile whose .dbf is missing: no attributes at all
  std::string crs_note;                 // a warning when the CRS was taken from the format's rule (GeoJSON, TopoJSON: WGS 84)
};

// A rectangle in a layer's coordinates (the target CRS's, when one is given).
struct window {
  double min_x = 0, min_y = 0, max_x = 0, max_y = 0;
};

struct read_options {
  std::string numeric_field;             // "" for none
  std::string assume_crs;                // used when the layer declares no CRS
  const crs_description* target = nullptr;  // transform into this CRS when it differs
  // Only the features whose envelope meets this rectangle (an OGR spatial filter, in the
  // target CRS: turned into the layer's own for the filter): a partition of a partitioned
  // build. Features without a geometry are then not read.
  std::optional<window> only_within;
  // Features read by FID as well, after those within the window (those it cannot find: no
  // geometry, or none that can be placed).
  std::vector<std::int64_t> also_fids;
  // Fingerprint the files (SHA-256): false for a partition's read, whose files the run's first
  // read has already fingerprinted.
  bool fingerprint = true;
  // Given, each feature goes to it as read (its geometry linear, 2D, in the target CRS; null
  // when it has none or it could not be transformed) and none is kept in `features`.
  std::function<void(std::int64_t fid, const OGRGeometry* geometry)> each;
};

// Throws urbandict::error with status::input_open (cannot open source or layer) or
// status::input_invalid (no CRS, not polygons, missing or non-numeric field), naming the file,
// the layer and the field.
vector_layer read_vector_layer(const std::string& role, const request::vector_source& source,
                               const read_options& options, const progress& progress);

// The layer's feature count as its driver gives it cheaply (a GeoPackage's, a Shapefile's),
// or nothing where only reading every feature would tell. Never throws: an input that cannot
// be opened is said by read_vector_layer.
std::optional<std::int64_t> count_features(const std::string& role, const request::vector_source& source);

}  // namespace urbandict::io
