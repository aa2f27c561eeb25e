# The urbandict command-line tool: a thin client of the C ABI only, as GDAL's utilities are of
# GDAL's C API. It links liburbandict and nothing of the engine.
add_executable(urbandict_cli main.cpp)
set_target_properties(urbandict_cli PROPERTIES OUTPUT_NAME urbandict)
# For engine/core/utf8.hpp alone, which is header-only: one UTF-8 check for engine and CLI.
target_include_directories(urbandict_cli PRIVATE ${PROJECT_SOURCE_DIR}/engine)
# A city's build makes millions of small allocations (GEOS overlays, the queue's tables).
# mimalloc (Debian's libmimalloc-dev) in place of glibc's malloc made the 100 000-plot build
# about 9 % faster with a 5-10 % smaller peak, side by side (docs/benchmarks.md). It is linked
# first and kept even though nothing calls it by name, so it serves the whole process, GDAL,
# GEOS and PROJ included. The library leaves the allocator to its host (QGIS, Python). Not in
# the sanitizer builds, whose runtimes must own malloc themselves.
set(cli_allocator "")
if(URBANDICT_SANITIZER STREQUAL "")
  find_package(mimalloc 2.0 REQUIRED)
  target_link_options(urbandict_cli PRIVATE "LINKER:--no-as-needed")
  set(cli_allocator mimalloc)  # first, so its malloc is the one the whole process binds to
endif()
target_link_libraries(urbandict_cli PRIVATE ${cli_allocator} urbandict::urbandict CLI11::CLI11 nlohmann_json::nlohmann_json urbandict_warnings)
# Installed, it finds the library of its own prefix, wherever that prefix is.
set_target_properties(urbandict_cli PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS urbandict_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
