add_subdirectory(capi)
add_subdirectory(cli)
