cmake_minimum_required(VERSION 3.25)

# The release version; the C ABI carries its own version (UD_ABI_VERSION in urbandict.h).
project(urbandict VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# Only the C ABI is exported: everything else is hidden (as proj.h and geos_c.h do).
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_C_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(URBANDICT_BUILD_TESTS "Build the test suite" ON)
option(URBANDICT_BUILD_BENCHMARKS "Build the Google Benchmark kernels" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(warnings)
include(sanitizers)
include(gdal)
include(proj)
include(geos)
include(geographiclib)
include(sqlite)
include(openssl)
include(nlohmann_json)
include(cli11)
include(kissfft)
include(embed_schemas)

include(GNUInstallDirs)

add_subdirectory(engine)
add_subdirectory(plugin)
include(install)

if(URBANDICT_BUILD_TESTS)
  include(gtest)
  enable_testing()
  add_subdirectory(tests)
endif()
