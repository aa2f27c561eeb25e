# The fuzz targets (docs/fuzzing-and-sanitizers.md). Their entry points are one library, used by
# the libFuzzer executables of the fuzzer build (scripts/fuzz.sh) and, in every build, by the
# test that replays the kept crash inputs and the seed corpora.
add_library(urbandict_fuzz_targets STATIC
  request_input.cpp
  geometry_input.cpp
  run_input.cpp
  run_support.cpp
  vsi_input.cpp
  result_input.cpp
  ../support/engine_support.cpp
  # The whole-run target goes through the C ABI; compiled in, as the engine is.
  ${PROJECT_SOURCE_DIR}/plugin/capi/urbandict.cpp)
target_include_directories(urbandict_fuzz_targets PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  PRIVATE ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/plugin/capi)
target_compile_definitions(urbandict_fuzz_targets PRIVATE URBANDICT_SAMPLE_DATA="${URBANDICT_SAMPLE_DATA}")
target_link_libraries(urbandict_fuzz_targets PUBLIC urbandict::engine PRIVATE GDAL::GDAL SQLite::SQLite3 urbandict_warnings)

add_executable(urbandict_fuzz_regressions regressions_test.cpp)
target_compile_definitions(urbandict_fuzz_regressions PRIVATE URBANDICT_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(urbandict_fuzz_regressions PRIVATE urbandict_fuzz_targets GTest::gtest GTest::gtest_main urbandict_warnings)
gtest_discover_tests(urbandict_fuzz_regressions DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT 300)

if(URBANDICT_SANITIZER STREQUAL "fuzzer")
  foreach(target request geometry run vsi result)
    add_executable(fuzz_${target} fuzz_main.cpp)
    target_compile_definitions(fuzz_${target} PRIVATE URBANDICT_FUZZ_ENTRY=${target}_input)
    target_link_libraries(fuzz_${target} PRIVATE urbandict_fuzz_targets urbandict_warnings)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()
