find_package(nlohmann_json 3 REQUIRED)   # nlohmann_json::nlohmann_json (Debian: nlohmann-json3-dev)
