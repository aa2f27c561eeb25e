# What `cmake --install` puts in the prefix, besides the targets' own install() rules
# (plugin/capi, plugin/cli, plugin/python): the CMake package (find_package(urbandict) giving
# urbandict::urbandict) and the pkg-config file. Both are relocatable: they locate the prefix
# from where they were installed, so `cmake --install build --prefix /any/where` works.
include(CMakePackageConfigHelpers)

set(URBANDICT_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/urbandict)

install(EXPORT urbandictTargets
  NAMESPACE urbandict::
  DESTINATION ${URBANDICT_INSTALL_CMAKEDIR}
  COMPONENT dev)

# The ABI revision, as the header states it, for consumers that check it at configure time.
file(STRINGS ${PROJECT_SOURCE_DIR}/plugin/capi/urbandict.h URBANDICT_ABI_VERSION
     REGEX "^#define UD_ABI_VERSION +[0-9]+")
string(REGEX REPLACE ".* ([0-9]+)$" "\\1" URBANDICT_ABI_VERSION "${URBANDICT_ABI_VERSION}")

configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/templates/urbandictConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/urbandictConfig.cmake
  INSTALL_DESTINATION ${URBANDICT_INSTALL_CMAKEDIR})
# The C ABI keeps its released functions across versions (urbandict.h, STABILITY), so any
# later release of the same major version serves a consumer.
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/urbandictConfigVersion.cmake
  VERSION ${PROJECT_VERSION}
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/urbandictConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/urbandictConfigVersion.cmake
  DESTINATION ${URBANDICT_INSTALL_CMAKEDIR}
  COMPONENT dev)

# pkg-config: the prefix is found from the .pc file's own folder (${pcfiledir}).
file(RELATIVE_PATH URBANDICT_PC_TO_PREFIX /prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig /prefix)
configure_file(${CMAKE_CURRENT_LIST_DIR}/templates/urbandict.pc.in
  ${CMAKE_CURRENT_BINARY_DIR}/urbandict.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/urbandict.pc
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig
  COMPONENT dev)
