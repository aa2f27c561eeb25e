# The urbandict command-line tool: a thin client of the C ABI only, as GDAL's utilities are of
# GDAL's C API. It links liburbandict and nothing of the engine.
add_executable(urbandict_cli main.cpp)
set_target_properties(urbandict_cli PROPERTIES OUTPUT_NAME urbandict)
target_link_libraries(urbandict_cli PRIVATE urbandict::urbandict CLI11::CLI11 nlohmann_json::nlohmann_json urbandict_warnings)
# Installed, it finds the library of its own prefix, wherever that prefix is.
set_target_properties(urbandict_cli PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS urbandict_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
