#pragma once
// Reading a polygon layer from any OGR source, read-only, into plain values: per feature its
// FID, its geometry as 2D linear WKB (in the target CRS when one is given) and an optional
// numeric value (a height or floor count).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/progress.hpp"
#include "io/crs.hpp"
#include "io/fingerprint.hpp"
#include "request/request.hpp"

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

struct read_options {
  std::string numeric_field;             // "" for none
  std::string assume_crs;                // used when the layer declares no CRS
  const crs_description* target = nullptr;  // transform into this CRS when it differs
};

// Throws urbandict::error with status::input_open (cannot open source or layer) or
// status::input_invalid (no CRS, not polygons, missing or non-numeric field), naming the file,
// the layer and the field.
vector_layer read_vector_layer(const std::string& role, const request::vector_source& source,
                               const read_options& options, const progress& progress);

}  // namespace urbandict::io
