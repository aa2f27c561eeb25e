#pragma once
// What the whole-run fuzz targets share: the small city the bytes encode (run_input.cpp says
// how), written with OGR to a GeoPackage; a scratch directory; one run through the C ABI.
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace urbandict::fuzz {

struct ring_record {
  bool building = false;
  int floors = 0;
  std::vector<std::pair<double, double>> points;
};

struct decoded_city {
  double eps = 1;
  unsigned flags = 0;
  std::vector<ring_record> records;
  bool any_parcel() const;
  bool with_buildings() const { return (flags & 64) == 0; }
};

// The run encoding of run_input.cpp.
decoded_city decode_city(const std::uint8_t* data, std::size_t size);
// Writes the parcels (and, with_buildings(), the buildings with their floors) as layers
// "parcels" and "buildings" of a new GeoPackage at `path` (any GDAL path, /vsimem/ too).
void write_city(const decoded_city& city, const std::string& path);
// The build request's parameters for the city at `parcels`, as its flags say.
nlohmann::json build_parameters(const decoded_city& city, const std::string& parcels);

std::string file_bytes(const std::string& path);
std::vector<std::string> names_in(const std::string& dir);

// A new directory in /dev/shm (else /tmp), removed with what is in it.
struct scratch_directory {
  std::string path;
  scratch_directory();
  ~scratch_directory();
  scratch_directory(const scratch_directory&) = delete;
  scratch_directory& operator=(const scratch_directory&) = delete;
};

struct run_outcome {
  int status = 1;
  std::string message;
  nlohmann::json report;
};

// One ud_run() of `request` in a new context.
run_outcome run(const nlohmann::json& request);

}  // namespace urbandict::fuzz
