find_package(PROJ 9 CONFIG REQUIRED)     # PROJ::proj (Debian: libproj-dev)
