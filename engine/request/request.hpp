#pragma once
// A validated run request: the JSON the C ABI receives, checked against schemas/v1 and turned
// into plain values for the pipeline's stages.
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace urbandict::request {

struct vector_source {
  std::string path;
  std::string layer;  // empty: the source's only layer
};

// What a run reads, shared by every algorithm.
struct inputs {
  std::optional<vector_source> parcels;
  std::optional<vector_source> buildings;
  std::string height_field;  // empty: none
  std::string floors_field;  // empty: none
  double storey_height_m = 3.0;
  std::string raster;        // empty: none
  std::string result;        // a result GeoPackage the algorithm reads (cut, export, report, synthesize); empty: none
  std::string assume_crs;    // empty: inputs must declare their CRS
  double min_area_m2 = 1.0;
  double building_share_min = 0.1;
};

struct run_request {
  std::string algorithm;
  nlohmann::json parameters;  // as validated, defaults filled in: recorded in reports
  request::inputs inputs;
  std::string output;         // build
  bool overwrite = false;     // build
};

// Parses and validates a request; throws urbandict::error(status::bad_request) naming the
// first bad field.
run_request parse(const std::string& request_json);

// schemas/v1/algorithms.json expanded: each algorithm with its parameter objects in full.
nlohmann::json algorithms_description();

}  // namespace urbandict::request
