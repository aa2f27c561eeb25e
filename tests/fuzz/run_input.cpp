// Fuzz target: the whole `build`, through the C ABI, on a small GeoPackage made from the bytes.
//
// Bytes: [eps][flags] then records [kind][n] [n x (int16 x, int16 y)], little-endian, where
//   eps   = 0.05 + 5 * byte / 255 metres
//   flags bit 0 mirror, bit 1 max norm, bit 2 relative units, bits 3-4 angles 8/16/32/64,
//         bit 5 lambda 0.5, bit 6 no buildings layer (building records are then dropped)
//   kind  bit 0: a building (else a parcel); the other bits: the building's floors
//   n     = 3 + byte % 14 vertices, each (x, y) = base + 5 cm x (int16, int16) in EPSG:32628
//           around the Tenerife sample (scripts: tests/fuzz/make_seeds.py quantises real ones).
// At most 12 records. The ring is closed by repeating its first vertex; it may cross itself,
// repeat points or enclose nothing: that is for the engine to handle.
#include <filesystem>

#include "core/utf8.hpp"
#include "fuzz_targets.hpp"
#include "run_support.hpp"
#include "urbandict.h"

namespace urbandict::fuzz {

void run_input(const std::uint8_t* data, std::size_t size) {
  const decoded_city d = decode_city(data, size);
  if (!d.any_parcel()) return;  // `build` needs parcels; nothing of the engine to test

  scratch_directory dir;
  const std::string input = dir.path + "/city.gpkg";
  write_city(d, input);
  const std::string input_before = file_bytes(input);

  nlohmann::json parameters = build_parameters(d, input);
  // Twice to the same path (the request, output path included, is recorded in the output):
  // the same bytes both times.
  parameters["output"] = dir.path + "/dictionary.gpkg";
  std::vector<std::string> outputs;
  for (int attempt = 0; attempt < 2; ++attempt) {
    const run_outcome outcome = run({{"algorithm", "build"}, {"parameters", parameters}});
    require(file_bytes(input) == input_before, "the input GeoPackage was modified");
    if (outcome.status != UD_OK) {
      // No usable polygon among the parcels is the one refusal these inputs may meet.
      require(outcome.status == UD_INPUT_INVALID, "status " + std::to_string(outcome.status) + ": " + outcome.message);
      require(is_utf8(outcome.message) && !outcome.message.empty(), "a bad error message: " + outcome.message);
      require(names_in(dir.path) == std::vector<std::string>{"city.gpkg"}, "a failed run left files behind");
      return;
    }
    require(outcome.report["structures"]["count"].get<std::int64_t>() >= 1, "a build without structures succeeded");
    require(names_in(dir.path) == std::vector<std::string>{"city.gpkg", "dictionary.gpkg"}, "the run left other files than its output");
    outputs.push_back(file_bytes(parameters["output"]));
    std::filesystem::remove(parameters["output"].get<std::string>());
  }
  require(outputs[0] == outputs[1], "the same input gave two different outputs");
}

}  // namespace urbandict::fuzz
