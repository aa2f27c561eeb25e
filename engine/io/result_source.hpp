#pragma once
// Reading a result of urbandict build (or cut) back, read-only, through OGR: the run table and
// the dictionary's layers as plain values, one struct per layer with its fields by name (as in
// schemas/v1/layers.json) and each geometry as 2D ISO WKB in the layers' CRS. For the
// algorithms that work on a dictionary (cut, synthesize, export, report).
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

class GDALDataset;

namespace urbandict::io {

using wkb_bytes = std::vector<unsigned char>;  // empty: no geometry

struct result_structure {
  std::int64_t fid = 0, structure_id = 0, source_fid = 0, building_count = 0;
  std::string source, parcel_fids, building_fids;
  double area_m2 = 0, perimeter_m = 0, building_area_m2 = 0;
  std::optional<double> height_m, max_height_m, scale_factor;
  wkb_bytes geometry;
};

struct result_word {
  std::int64_t fid = 0, word_id = 0, structure_id = 0, source_fid = 0, member_count = 0, building_count = 0, cluster_id = 0;
  std::string parcel_fids;
  double max_error_m = 0, mean_error_m = 0, area_m2 = 0;
  std::optional<double> height_m;
  wkb_bytes geometry;
};

struct result_instance {
  std::int64_t fid = 0, structure_id = 0, parcel_fid = 0, word_id = 0, cluster_id = 0;
  std::string parcel_fids;
  double rotation_deg = 0, dx = 0, dy = 0, error_m = 0, parcel_error_m = 0, building_error_m = 0;
  bool mirrored = false;
  std::optional<double> iou, hausdorff_m;
  wkb_bytes geometry;
};

struct result_instance_building {
  std::int64_t fid = 0, structure_id = 0, word_id = 0, word_building_fid = 0;
  std::optional<double> height_m;
  wkb_bytes geometry;
};

struct result_cluster {
  std::int64_t fid = 0, cluster_id = 0, word_count = 0, structure_count = 0, structures_served = 0;
  double radius_m = 0;
  std::string word_ids;
  wkb_bytes geometry;
};

struct result_acquisition_site {
  std::int64_t fid = 0, rank = 0, cluster_id = 0, word_count = 0, structures_served = 0, cumulative_served = 0;
  double radius_m = 0, cumulative_share = 0;
  std::optional<double> served_per_m;
  wkb_bytes geometry;
};

struct result_tree_node {
  std::int64_t node = 0;
  std::int64_t parent = 0;  // 0: a root (NULL in the layer)
  std::int64_t representative = 0, representative_fid = 0, members = 0, step = 0;
  double formed_at_error_m = 0;
};

struct result_step {
  std::int64_t step = 0, words = 0, clusters = 0, word_sites = 0;
  std::string kind;  // merge | join | retire
  double cost = 0, queue_key = 0, mean_site_radius_m = 0, instancing_benefit = 0, clustering_benefit = 0;
};

struct result_dataset {
  std::string path;
  std::string crs_wkt;                       // WKT2 of the spatial layers' CRS
  std::map<std::string, std::string> run;    // the run table, every key
  nlohmann::json request;                    // {"algorithm", "parameters"} as run (the run table's "request")
  // The parameters the dictionary was built with: the request's own for a build; for a cut,
  // those of the build it came from (the run table's "build.request").
  nlohmann::json build_parameters;
  std::vector<result_structure> structures;  // each vector in FID order
  std::vector<result_word> words;
  std::vector<result_instance> instances;
  std::vector<result_instance_building> instance_buildings;
  std::vector<result_cluster> clusters;
  std::vector<result_acquisition_site> acquisition_sites;  // by rank; empty in results written before the layer existed
  std::vector<result_tree_node> class_tree;
  std::vector<result_step> steps;
};

// Opens `path` read-only and reads all of the above. Throws urbandict::error: status::input_open
// if it cannot be opened, status::input_invalid naming the file, the layer and the field when it
// is not a urbandict result (a layer, a field or the run table's request missing or unreadable).
result_dataset read_result(const std::string& path);

// Throws urbandict::error(status::input_invalid) naming the table, row and field of the first
// value in a numeric field of `layer` that is not a number (or null): SQLite keeps a text in
// any column, and OGR reads it as 0. read_result checks every layer it reads; an export that
// copies layers checks them all. A layer that is not there is not checked.
void check_numeric_fields(GDALDataset& ds, const std::string& path, const std::string& layer);

// The run table's numeric rows as read_result checks them: a count ("count.*") is a whole
// number of decimal digits that fits in 64 bits; the eps ("metric.eps") a finite positive
// number. nullopt when the text is not one.
std::optional<std::int64_t> run_count(const std::string& text);
std::optional<double> run_eps(const std::string& text);

}  // namespace urbandict::io
