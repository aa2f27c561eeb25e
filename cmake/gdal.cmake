find_package(GDAL 3.6 CONFIG REQUIRED)   # GDAL::GDAL (Debian: libgdal-dev)
