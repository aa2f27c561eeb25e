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
set_target_properties(urbandict PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION 1
  PUBLIC_HEADER urbandict.h
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/urbandict.map)
install(TARGETS urbandict EXPORT urbandictTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT runtime NAMELINK_COMPONENT dev
  PUBLIC_HEADER DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT dev
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
