// libFuzzer's entry for one target: URBANDICT_FUZZ_ENTRY names the function of fuzz_targets.hpp.
// A broken promise aborts, so libFuzzer records the input as a crash.
#include <cstdio>
#include <cstdlib>

#include <gdal.h>

#include "fuzz_targets.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  GDALAllRegister();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    urbandict::fuzz::URBANDICT_FUZZ_ENTRY(data, size);
  } catch (const urbandict::fuzz::broken_promise& e) {
    std::fprintf(stderr, "broken promise: %s\n", e.what());
    std::abort();
  }
  return 0;
}
