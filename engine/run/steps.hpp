#pragma once
// The steps algorithms share: the layers read, repaired, assembled into structures and described
// (every algorithm that reads parcels or buildings), and the report's common members.
#include <array>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "core/progress.hpp"
#include "core/stage_clock.hpp"
#include "geom/metric_frame.hpp"
#include "geom/structures.hpp"
#include "io/fingerprint.hpp"
#include "io/gdal_errors.hpp"
#include "io/raster_source.hpp"
#include "io/vector_source.hpp"
#include "run/build_progress.hpp"
#include "run/context.hpp"
#include "similarity/image_signature.hpp"

namespace urbandict::run {

// The parameters that name an input file, as the report's `inputs` and the run table name them.
inline constexpr const char* input_roles[] = {"parcels", "buildings", "raster", "result"};

// The path a request gives for each of input_roles, in that order ("" when none).
std::array<std::string, 4> input_paths(const request::inputs& in);

// The report's list of the files an input is made of.
nlohmann::json files_json(const std::vector<io::file_fingerprint>& files);

// Minimum, median, mean, maximum and total of some values ({} for none).
nlohmann::json stats_json(std::vector<double> values);

// The report's section of one vector input: the layer, its CRS and files, and its features'
// fate (`rejected` may hold the other layer's too).
nlohmann::json vector_input_json(const io::vector_layer& layer, std::int64_t accepted, std::int64_t repaired,
                                 const std::vector<geom::rejected_feature>& rejected);

// The report's structures section, one structure at a time.
struct structure_tally {
  std::vector<double> areas;
  std::int64_t joined = 0, with_buildings = 0;
  void add(const geom::structure& s);
  nlohmann::json section() const;
};

// The report's rejected section: the count, per reason, and the first 20.
nlohmann::json rejected_json(const std::vector<geom::rejected_feature>& rejected);

// The libraries' versions, as every report records them.
nlohmann::json versions_json();

// The report as the text a run returns, with its warnings and GDAL's. GDAL's messages may
// quote bytes of an input that are not UTF-8: those are replaced (U+FFFD), as JSON holds
// nothing else.
std::string finished_report(nlohmann::json& report, const nlohmann::json& warnings, const io::gdal_error_capture& gdal_errors);

// The report of an algorithm that reads a result, not parcels and buildings, with what every
// report carries.
std::string result_report(const context& c, nlohmann::json report);

// The shared steps, in order: read the inputs, repair and assemble them into structures,
// describe the inputs (the report's inputs, structures and rejected sections). Made in place by
// the algorithm that reads layers, which then adds its own sections to `report`.
struct assembled_inputs {
  // `image_weight` is the algorithm's (0 for one without an image term): the raster's sampler
  // is made only for a positive one.
  assembled_inputs(context& c, double image_weight, const progress& progress);
  assembled_inputs(const assembled_inputs&) = delete;  // `images` points to `frame` and `raster`
  assembled_inputs& operator=(const assembled_inputs&) = delete;

  build_progress_plan plan;
  // Stage seconds before the dictionary's own, for the report's dictionary.timing (never
  // written to the output: they vary).
  stage_clock clock;
  nlohmann::json early_timing = nlohmann::json::object();
  std::optional<io::vector_layer> parcels, buildings;
  const io::vector_layer* frame_layer = nullptr;  // the parcels, else the buildings
  std::string frame_what;
  std::optional<geom::metric_frame> frame;
  geom::assembly built;
  nlohmann::json report;
  std::optional<io::raster_source> raster;  // opened once: for its report, and for image signatures
  double summarised = 0;                    // the progress once the inputs are described
  std::optional<similarity::image_sampler> images;

private:
  void read_inputs(context& c, const progress& progress);
  void assemble(context& c, const progress& progress);
  void describe_inputs(context& c, const progress& progress);
  void describe_structures();
};

}  // namespace urbandict::run
