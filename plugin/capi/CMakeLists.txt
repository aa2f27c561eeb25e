# liburbandict.so: the C ABI, and the only symbols it exports (ud_*). The engine is linked in
# statically and hidden; a version script makes sure nothing else leaks out.
add_library(urbandict SHARED urbandict.cpp)
add_library(urbandict::urbandict ALIAS urbandict)
target_compile_definitions(urbandict PRIVATE URBANDICT_BUILDING)
target_include_directories(urbandict PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(urbandict PRIVATE urbandict::engine urbandict_warnings)
target_link_options(urbandict PRIVATE
  -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/urbandict.map -Wl,--no-undefined)
# The library looks beside itself first (RUNPATH $ORIGIN), for the QGIS plugin zip, which
# ships it in urbandict/libs/ with the dependencies that no QGIS package brings (GeographicLib,
# KISS FFT: plugin/qgis/CMakeLists.txt). Beside the built or installed library there is nothing
# of those, so there the system's are found as ever. Built with the install RUNPATH, which is
# exactly $ORIGIN: a build RUNPATH would be padded with an empty entry for the install rewrite.
set_target_properties(urbandict PROPERTIES
  INSTALL_RPATH "\$ORIGIN"
  BUILD_WITH_INSTALL_RPATH ON
  VERSION ${PROJECT_VERSION} SOVERSION 1
  PUBLIC_HEADER urbandict.h
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/urbandict.map)
install(TARGETS urbandict EXPORT urbandictTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT runtime NAMELINK_COMPONENT dev
  PUBLIC_HEADER DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT dev
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
