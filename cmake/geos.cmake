find_package(GEOS 3.11 CONFIG REQUIRED)  # GEOS::geos_c, the reentrant C API (Debian: libgeos-dev)
