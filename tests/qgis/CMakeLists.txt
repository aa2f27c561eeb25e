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
  URBANDICT_SCRATCH=${scratch})

add_test(NAME python.binding COMMAND ${DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python_binding_test.py)
set_tests_properties(python.binding PROPERTIES ENVIRONMENT "${common_env}" TIMEOUT 300)
