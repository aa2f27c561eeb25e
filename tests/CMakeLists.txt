# Unit tests beside the module they test (tests/unit/<module>/), whole builds through the engine
# and the C ABI (tests/integration/<module>/), end-to-end tests of the CLI on real files
# (tests/e2e/). Test data: tests/data (see its README) and sample_gpkg.
set(URBANDICT_TEST_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)
set(URBANDICT_SAMPLE_DATA ${PROJECT_SOURCE_DIR}/sample_gpkg)

# The header compiles as C99 and links against the library: a C host can use it as it is.
add_executable(capi_c99_test unit/capi/c99_compile_test.c)
set_target_properties(capi_c99_test PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_link_libraries(capi_c99_test PRIVATE urbandict::urbandict urbandict_warnings)
add_test(NAME capi.c99_header COMMAND capi_c99_test)

# Each test's time limit, scaled in the sanitizer builds, which make everything slower: under
# TSan the search over 20 000 copies took more than 300 s (cmake/sanitizers.cmake).
set(limit_scale 1)
if(URBANDICT_SANITIZER STREQUAL "thread")
  set(limit_scale 6)
elseif(URBANDICT_SANITIZER)
  set(limit_scale 3)
endif()
math(EXPR test_limit "300 * ${limit_scale}")
math(EXPR robustness_limit "120 * ${limit_scale}")

add_executable(urbandict_unit_tests
  unit/core/progress_test.cpp
  unit/request/request_test.cpp
  unit/request/json_schema_suite_test.cpp
  unit/io/vector_source_test.cpp
  unit/io/raster_source_test.cpp
  unit/io/input_paths_test.cpp
  unit/io/layer_styles_test.cpp
  unit/geom/repair_test.cpp
  unit/geom/metric_frame_test.cpp
  unit/geom/structures_test.cpp
  unit/similarity/align_test.cpp
  unit/similarity/signature_test.cpp
  unit/similarity/batch_test.cpp
  unit/similarity/image_signature_test.cpp
  unit/similarity/neighbours_test.cpp
  unit/reconstruct/placement_test.cpp
  unit/export/export_test.cpp
  unit/run/build_progress_test.cpp
  unit/run/registry_test.cpp
  unit/run/partitions_at_once_test.cpp
  unit/dictionary/cut_levels_test.cpp
  support/engine_support.cpp
  support/test_support.cpp
  support/tiled_city.cpp)
target_include_directories(urbandict_unit_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(urbandict_unit_tests PRIVATE
  URBANDICT_TEST_DATA="${URBANDICT_TEST_DATA}" URBANDICT_SAMPLE_DATA="${URBANDICT_SAMPLE_DATA}"
  URBANDICT_JSON_SCHEMA_SUITE="/usr/share/json-schema-test-suite/tests/draft7")
target_link_libraries(urbandict_unit_tests PRIVATE urbandict::engine urbandict::urbandict SQLite::SQLite3 GTest::gtest GTest::gtest_main urbandict_warnings)
gtest_discover_tests(urbandict_unit_tests DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT ${test_limit})

# Whole builds through the engine and the C ABI, on real files, checked module by module
# (tests/integration/<module>/): slower than the unit tests, faster than the CLI's e2e ones.
add_executable(urbandict_integration_tests
  integration/io/result_source_test.cpp
  integration/dictionary/discover_test.cpp
  integration/dictionary/cut_test.cpp
  integration/dictionary/acquisition_sites_test.cpp
  integration/synthesize/synthesize_test.cpp
  integration/capi/capi_test.cpp
  integration/partition/partitioned_build_test.cpp
  support/engine_support.cpp
  support/ray_check.cpp
  support/test_support.cpp
  support/tiled_city.cpp)
target_include_directories(urbandict_integration_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(urbandict_integration_tests PRIVATE
  URBANDICT_TEST_DATA="${URBANDICT_TEST_DATA}" URBANDICT_SAMPLE_DATA="${URBANDICT_SAMPLE_DATA}")
target_link_libraries(urbandict_integration_tests PRIVATE urbandict::engine urbandict::urbandict SQLite::SQLite3 GTest::gtest GTest::gtest_main urbandict_warnings)
gtest_discover_tests(urbandict_integration_tests DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT ${test_limit})

add_executable(urbandict_e2e_tests e2e/cli_test.cpp e2e/export_test.cpp e2e/image_export_test.cpp support/test_support.cpp)
target_include_directories(urbandict_e2e_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(urbandict_e2e_tests PRIVATE
  URBANDICT_TEST_DATA="${URBANDICT_TEST_DATA}" URBANDICT_SAMPLE_DATA="${URBANDICT_SAMPLE_DATA}"
  URBANDICT_CLI="$<TARGET_FILE:urbandict_cli>" URBANDICT_LIBRARY="$<TARGET_FILE:urbandict>"
  URBANDICT_SCHEMAS="${PROJECT_SOURCE_DIR}/schemas/v1" URBANDICT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(urbandict_e2e_tests PRIVATE urbandict::engine GTest::gtest GTest::gtest_main urbandict_warnings)
add_dependencies(urbandict_e2e_tests urbandict_cli)
gtest_discover_tests(urbandict_e2e_tests DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT ${test_limit})

# The HTML report through the CLI, rendered by headless Chromium; the screenshot is kept in
# tests/artifacts of the build directory.
find_program(URBANDICT_CHROMIUM chromium)
if(URBANDICT_CHROMIUM)
  add_test(NAME report.html COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/e2e/report_html_test.py)
  set_tests_properties(report.html PROPERTIES TIMEOUT 300 ENVIRONMENT
    "URBANDICT_CLI=$<TARGET_FILE:urbandict_cli>;URBANDICT_SAMPLE_DATA=${URBANDICT_SAMPLE_DATA};URBANDICT_ARTIFACTS=${CMAKE_CURRENT_BINARY_DIR}/artifacts;URBANDICT_CHROMIUM=${URBANDICT_CHROMIUM}")
else()
  message(WARNING "chromium is not installed: the HTML report's rendering test is not registered. Run scripts/setup.sh.")
endif()

# The docs' generated blocks (scripts/docs.py): every quoted command output is rerun with the
# built CLI and every options or algorithms table remade from schemas/v1/algorithms.json; the
# test fails naming each block that differs, with a diff. It needs ogrinfo and sqlite3
# (scripts/setup.sh installs both). Not in the sanitizer builds: there the docs' C example would
# link the instrumented library without the sanitizer's runtime.
if(NOT URBANDICT_SANITIZER)
  add_test(NAME Docs.GeneratedBlocksAreCurrent
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/docs.py --check --cli $<TARGET_FILE:urbandict_cli>)
  set_tests_properties(Docs.GeneratedBlocksAreCurrent PROPERTIES TIMEOUT 240)
endif()

# The status codes and the version, declared once (schemas/v1/status.json, project(VERSION)):
# fails naming each committed block of urbandict.h, ud_errstr(), urbandict::status or the Python
# binding that scripts/generate_status.py would write otherwise, with a diff.
add_test(NAME Status.GeneratedBlocksAreCurrent COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/generate_status.py --check)

# The bad-input corpus and the fault tests (docs/robustness.md): the CLI as a separate process
# (signals and hangs are seen, not suffered) and the C ABI in process.
add_executable(urbandict_robustness_tests e2e/bad_inputs_test.cpp e2e/faults_test.cpp support/process.cpp support/test_support.cpp)
target_include_directories(urbandict_robustness_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(urbandict_robustness_tests PRIVATE
  URBANDICT_TEST_DATA="${URBANDICT_TEST_DATA}" URBANDICT_SAMPLE_DATA="${URBANDICT_SAMPLE_DATA}"
  URBANDICT_CLI="$<TARGET_FILE:urbandict_cli>" URBANDICT_SCHEMAS="${PROJECT_SOURCE_DIR}/schemas/v1"
  URBANDICT_BAD_CASES="${CMAKE_CURRENT_SOURCE_DIR}/e2e/bad_input_cases.json")
target_link_libraries(urbandict_robustness_tests PRIVATE urbandict::engine urbandict::urbandict GTest::gtest GTest::gtest_main urbandict_warnings)
add_dependencies(urbandict_robustness_tests urbandict_cli)
gtest_discover_tests(urbandict_robustness_tests DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT ${robustness_limit} LABELS robustness)

# Google Benchmark kernels (not run by CTest: timings are not tests).
if(URBANDICT_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(urbandict_bench bench/structures_bench.cpp bench/compare_bench.cpp support/engine_support.cpp support/test_support.cpp)
  target_include_directories(urbandict_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(urbandict_bench PRIVATE
    URBANDICT_TEST_DATA="${URBANDICT_TEST_DATA}" URBANDICT_SAMPLE_DATA="${URBANDICT_SAMPLE_DATA}")
  target_link_libraries(urbandict_bench PRIVATE urbandict::engine benchmark::benchmark kissfft::kissfft urbandict_warnings)
  # Its own executable: the k-nearest benchmark generates and caches large tiled layers in /tmp.
  add_executable(urbandict_neighbours_bench bench/neighbours_bench.cpp support/engine_support.cpp support/test_support.cpp support/tiled_city.cpp)
  target_include_directories(urbandict_neighbours_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(urbandict_neighbours_bench PRIVATE
    URBANDICT_TEST_DATA="${URBANDICT_TEST_DATA}" URBANDICT_SAMPLE_DATA="${URBANDICT_SAMPLE_DATA}")
  target_link_libraries(urbandict_neighbours_bench PRIVATE urbandict::engine benchmark::benchmark urbandict_warnings)
  # The eps-graph the dictionary measures, for scripts/bench_quality.py's exact minimum.
  add_executable(urbandict_eps_graph bench/eps_graph.cpp support/engine_support.cpp support/test_support.cpp)
  target_include_directories(urbandict_eps_graph PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(urbandict_eps_graph PRIVATE
    URBANDICT_TEST_DATA="${URBANDICT_TEST_DATA}" URBANDICT_SAMPLE_DATA="${URBANDICT_SAMPLE_DATA}")
  target_link_libraries(urbandict_eps_graph PRIVATE urbandict::engine urbandict_warnings)
endif()
add_subdirectory(qgis)
# Fuzz targets (libFuzzer, in the fuzzer build) and the replay of their crash inputs (every build).
add_subdirectory(fuzz)
