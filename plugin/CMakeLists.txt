add_subdirectory(capi)
add_subdirectory(cli)
add_subdirectory(python)
add_subdirectory(qgis)
