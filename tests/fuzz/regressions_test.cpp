// Replays every input the fuzzers found a fault with (tests/fuzz/regressions/<target>/), and
// their seed corpora (tests/fuzz/corpus/<target>/), through the same entry points libFuzzer
// calls, in the ordinary build: a fixed fault stays fixed in the README's test command.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gdal.h>

#include "fuzz_targets.hpp"

namespace {

namespace fs = std::filesystem;
using entry_point = void (*)(const std::uint8_t*, std::size_t);

std::vector<fs::path> inputs_of(const std::string& target) {
  std::vector<fs::path> files;
  for (const char* kind : {"regressions", "corpus"}) {
    const fs::path dir = fs::path(URBANDICT_FUZZ_DIR) / kind / target;
    if (!fs::is_directory(dir)) continue;
    for (const auto& entry : fs::directory_iterator(dir))
      if (entry.is_regular_file() && entry.path().filename() != "README.md") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

void replay(const std::string& target, entry_point entry) {
  GDALAllRegister();
  const auto files = inputs_of(target);
  ASSERT_FALSE(files.empty()) << "no inputs for the fuzz target " << target;
  for (const auto& file : files) {
    std::ifstream in(file, std::ios::binary);
    const std::vector<std::uint8_t> bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    try {
      entry(bytes.data(), bytes.size());
    } catch (const std::exception& e) {
      ADD_FAILURE() << file.string() << ": " << e.what();
    }
  }
}

TEST(FuzzRegressions, Request) { replay("request", &urbandict::fuzz::request_input); }
TEST(FuzzRegressions, Geometry) { replay("geometry", &urbandict::fuzz::geometry_input); }
TEST(FuzzRegressions, Run) { replay("run", &urbandict::fuzz::run_input); }
TEST(FuzzRegressions, Vsi) { replay("vsi", &urbandict::fuzz::vsi_input); }
TEST(FuzzRegressions, Result) { replay("result", &urbandict::fuzz::result_input); }

}  // namespace
