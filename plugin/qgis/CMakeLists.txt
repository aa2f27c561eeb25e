# The QGIS plugin zip (target qgis_plugin_zip): the plugin folder, the Python binding and the
# built library side by side in urbandict/libs/, so the binding finds the library next to
# itself. The staged folder (qgis_plugin/urbandict) is what the QGIS tests load, so they test
# exactly what the zip ships.
file(GLOB URBANDICT_QGIS_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/urbandict/*.py
  ${CMAKE_CURRENT_SOURCE_DIR}/urbandict/*.txt
  ${CMAKE_CURRENT_SOURCE_DIR}/urbandict/*.svg)

# metadata.txt is read by QGIS as it is; its version must follow the project's.
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/urbandict/metadata.txt URBANDICT_QGIS_VERSION REGEX "^version=")
if(NOT URBANDICT_QGIS_VERSION STREQUAL "version=${PROJECT_VERSION}")
  message(FATAL_ERROR "plugin/qgis/urbandict/metadata.txt says '${URBANDICT_QGIS_VERSION}', "
                      "the project is ${PROJECT_VERSION}: update metadata.txt")
endif()

set(URBANDICT_QGIS_STAGE ${CMAKE_BINARY_DIR}/qgis_plugin CACHE INTERNAL "staged QGIS plugin folder")
set(URBANDICT_QGIS_ZIP ${CMAKE_BINARY_DIR}/urbandict-qgis-plugin.zip CACHE INTERNAL "QGIS plugin zip")
set(stage ${URBANDICT_QGIS_STAGE}/urbandict)

# The library goes in under its soname, the name the binding (and the dynamic linker) look for,
# without its debug information, which would make the zip ten times larger.
if(CMAKE_STRIP)
  set(copy_library ${CMAKE_STRIP} --strip-debug -o ${stage}/libs/liburbandict.so.1 $<TARGET_FILE:urbandict>)
else()
  set(copy_library ${CMAKE_COMMAND} -E copy $<TARGET_FILE:urbandict> ${stage}/libs/liburbandict.so.1)
endif()

# The shared libraries the library needs that no package of QGIS's dependencies brings (the
# test qgis.zip_libraries checks every NEEDED of the zip against `apt-cache depends --recurse
# qgis`) go in beside it under their sonames, found through the library's $ORIGIN RUNPATH
# (plugin/capi/CMakeLists.txt): GeographicLib and KISS FFT. Not linked statically: Debian
# ships KISS FFT as a shared library only, and its libGeographicLib.a is not position
# independent (a shared library linked with it fails: "relocation R_X86_64_PC32 ... recompile
# with -fPIC").
# GeographicLib comes as the path of its .so (cmake/geographiclib.cmake): its soname is read
# from the file the path resolves to.
get_filename_component(geographiclib_real ${GeographicLib_LIBRARIES} REALPATH)
execute_process(COMMAND objdump -p ${geographiclib_real} OUTPUT_VARIABLE geographiclib_dynamic)
string(REGEX MATCH "SONAME +([^\n ]+)" geographiclib_match "${geographiclib_dynamic}")
if(NOT CMAKE_MATCH_1)
  message(FATAL_ERROR "cannot read the soname of ${geographiclib_real} (objdump -p)")
endif()
set(geographiclib_soname ${CMAKE_MATCH_1})
set(copy_bundled
  COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:kissfft::kissfft-float>
          ${stage}/libs/$<TARGET_SONAME_FILE_NAME:kissfft::kissfft-float>
  COMMAND ${CMAKE_COMMAND} -E copy ${geographiclib_real} ${stage}/libs/${geographiclib_soname})

add_custom_command(
  OUTPUT ${URBANDICT_QGIS_ZIP}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${stage}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${stage}/libs
  COMMAND ${CMAKE_COMMAND} -E copy ${URBANDICT_QGIS_SOURCES} ${stage}/
  COMMAND ${CMAKE_COMMAND} -E copy ${PROJECT_SOURCE_DIR}/plugin/python/urbandict.py ${stage}/libs/urbandict.py
  COMMAND ${CMAKE_COMMAND} -E touch ${stage}/libs/__init__.py
  COMMAND ${copy_library}
  ${copy_bundled}
  COMMAND ${CMAKE_COMMAND} -E rm -f ${URBANDICT_QGIS_ZIP}
  COMMAND ${CMAKE_COMMAND} -E chdir ${URBANDICT_QGIS_STAGE} ${CMAKE_COMMAND} -E tar cf ${URBANDICT_QGIS_ZIP} --format=zip urbandict
  DEPENDS ${URBANDICT_QGIS_SOURCES} ${PROJECT_SOURCE_DIR}/plugin/python/urbandict.py urbandict
  COMMENT "QGIS plugin zip: ${URBANDICT_QGIS_ZIP}"
  VERBATIM)
add_custom_target(qgis_plugin_zip ALL DEPENDS ${URBANDICT_QGIS_ZIP})
