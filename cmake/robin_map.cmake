# Open-addressing hash map for the dictionary queue's pair caches (header only).
find_package(tsl-robin-map CONFIG REQUIRED)  # tsl::robin_map (Debian: robin-map-dev)
