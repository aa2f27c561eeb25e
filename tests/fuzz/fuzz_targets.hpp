#pragma once
// The fuzz targets' entry points. libFuzzer calls each through LLVMFuzzerTestOneInput
// (fuzz_main.cpp, one executable per target, built with URBANDICT_SANITIZER=fuzzer), and the
// regression test (regressions_test.cpp) replays every input kept in tests/fuzz/regressions/
// <target>/ through the same functions in every build. An entry returns normally for any input
// the engine handles as it should (accepted, or refused with a clear error); a crash, a
// sanitizer report, an unexpected exception or a broken_promise is a finding.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace urbandict::fuzz {

// Something the engine promises did not hold for this input (the message says what).
struct broken_promise : std::logic_error {
  using std::logic_error::logic_error;
};

inline void require(bool holds, const std::string& what) {
  if (!holds) throw broken_promise(what);
}

// Request JSON text -> request::parse() (the C ABI's request path up to validation, nothing run).
void request_input(const std::uint8_t* data, std::size_t size);

// [2-byte length n][n bytes: parcel WKB][rest: building WKB] -> repair -> structure -> boundary
// signature -> prepare -> compare with a real Tenerife structure.
void geometry_input(const std::uint8_t* data, std::size_t size);

// A few parcels and buildings decoded from the bytes (run_input.cpp says how), written with OGR
// to a GeoPackage in a temporary directory, then a whole `build` through ud_run().
void run_input(const std::uint8_t* data, std::size_t size);

// [container][run encoding] -> the same city as a GeoPackage in a zip, a gzip, a tar or in
// memory, whole or with one byte changed, read through GDAL's virtual file systems by `build`.
void vsi_input(const std::uint8_t* data, std::size_t size);

// [command][edits] -> a real result changed by the edits (any table, row, column, value), then
// cut, export, report or synthesize on it (result_input.cpp says how).
void result_input(const std::uint8_t* data, std::size_t size);

}  // namespace urbandict::fuzz
