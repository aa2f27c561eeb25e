# Tests of urbandict inside its hosts, on real files: the Python binding under Debian's Python,
# the installed package (CMake and pkg-config consumers), and the QGIS Processing provider in
# the real QGIS (qgis_process.bin headless, and standalone PyQGIS). No mocks.
#
# QGIS runs with a throwaway HOME under this build tree for each test, so no test reads or
# writes a real profile, and tests do not share one.
set(DEBIAN_PYTHON /usr/bin/python3)
set(scratch ${CMAKE_CURRENT_BINARY_DIR}/scratch)
set(common_env
  URBANDICT_LIBRARY=$<TARGET_FILE:urbandict>
  URBANDICT_PYTHON=${PROJECT_SOURCE_DIR}/plugin/python
  URBANDICT_SAMPLE_DATA=${URBANDICT_SAMPLE_DATA}
  URBANDICT_TEST_DATA=${URBANDICT_TEST_DATA}
  URBANDICT_SCRATCH=${scratch}
  ${URBANDICT_SANITIZER_TEST_ENV})  # a sanitizer build's runtime, preloaded (cmake/sanitizers.cmake)

add_test(NAME python.binding COMMAND ${DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python_binding_test.py)
set_tests_properties(python.binding PROPERTIES ENVIRONMENT "${common_env}" TIMEOUT 300)
# urbandict.distributed on a Dask LocalCluster of 2 worker processes, one of them killed mid-run.
add_test(NAME python.distributed COMMAND ${DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/distributed_test.py)
set_tests_properties(python.distributed PROPERTIES ENVIRONMENT "${common_env}" TIMEOUT 900)
set(host_tests python.binding python.distributed packaging.install)

# The QGIS tests load the plugin folder staged by qgis_plugin_zip (plugin/qgis), which is
# exactly what the zip holds; one of them unpacks the zip itself.
if(EXISTS /usr/bin/qgis_process.bin)
  set(qgis_env ${common_env}
    URBANDICT_QGIS_PLUGIN_DIR=${URBANDICT_QGIS_STAGE}
    URBANDICT_QGIS_ZIP=${URBANDICT_QGIS_ZIP})
  add_test(NAME qgis.process COMMAND ${DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/qgis_process_test.py)
  add_test(NAME qgis.pyqgis COMMAND ${DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/pyqgis_test.py)
  # The zip on a machine with QGIS only: its libraries' needs, and loading with the system's
  # GeographicLib and KISS FFT hidden.
  add_test(NAME qgis.zip_libraries COMMAND ${DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/zip_libraries_test.py)
  set_tests_properties(qgis.zip_libraries PROPERTIES ENVIRONMENT "${qgis_env}" TIMEOUT 600)
  # qgis.process starts QGIS once per case (some 15 cases, about 1.5 min on an idle machine);
  # on a loaded one it took 9 min: the limit leaves room for that, not for a hang.
  set_tests_properties(qgis.process qgis.pyqgis PROPERTIES ENVIRONMENT "${qgis_env}" TIMEOUT 1800)
  list(APPEND host_tests qgis.process qgis.pyqgis qgis.zip_libraries)
else()
  # setup.sh installs QGIS; without it these tests would only fail to start.
  message(WARNING "QGIS (qgis_process.bin) is not installed: the QGIS tests are not registered. "
                  "Run scripts/setup.sh, or apt-get install qgis python3-qgis qgis-providers.")
endif()

# The installed package, used from outside: cmake --install into a temporary prefix, then the
# CLI, find_package(urbandict) and pkg-config consumers, and the Python binding.
add_test(NAME packaging.install
  COMMAND ${PROJECT_SOURCE_DIR}/tests/unit/capi/install_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR} ${scratch})
set_tests_properties(packaging.install PROPERTIES TIMEOUT 300 ENVIRONMENT "${URBANDICT_SANITIZER_TEST_ENV}")
if(URBANDICT_SANITIZER_HOST_ENV_MODIFICATION)
  set_tests_properties(${host_tests} PROPERTIES ENVIRONMENT_MODIFICATION "${URBANDICT_SANITIZER_HOST_ENV_MODIFICATION}")
endif()
