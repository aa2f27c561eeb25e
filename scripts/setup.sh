#!/usr/bin/env bash
# Installs the Debian 12 packages urbandict needs, only those missing (idempotent), then
# configures and builds into ./build. Used by demo.sh and test.sh; safe to run again.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"

packages=(cmake make g++ pkg-config libgdal-dev gdal-bin libproj-dev proj-bin libgeos-dev
  libgeographiclib-dev libsqlite3-dev libspatialite-dev libsqlite3-mod-spatialite sqlite3
  libgtest-dev libbenchmark-dev libssl-dev nlohmann-json3-dev libcli11-dev libkissfft-dev
  libmimalloc-dev  # the CLI's allocator (plugin/cli/CMakeLists.txt)
  python3-gdal python3-jsonschema
  python3-distributed  # Dask distributed: python3 -m urbandict.distributed (docs/scale.md)
  json-schema-test-suite  # proves the request checker (tests/unit/request/json_schema_suite_test.cpp)
  clang libclang-rt-14-dev  # libFuzzer, for scripts/fuzz.sh (docs/fuzzing-and-sanitizers.md)
  nodejs npm  # the 3D export tests' readers (glTF-Validator, three.js) come from npm: tests/export/npm_tools.sh
  chromium  # headless, renders the HTML report in its test
  qgis python3-qgis qgis-providers)  # QGIS 3.22, for the plugin's tests in the real QGIS (about 800 MB)

missing=()
for p in "${packages[@]}"; do
  # A Node.js from elsewhere brings its own npm (NodeSource's nodejs package does, and Debian's
  # npm package then conflicts with it): any working npm will do.
  if [ "$p" = npm ] && command -v npm > /dev/null 2>&1; then continue; fi
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "urbandict setup: installing ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The build directory, extra configure arguments and the targets to build can be changed for
# the sanitizer runs of test.sh (--asan: build-asan, --tsan: build-tsan); by default ./build, all.
build_type="${URBANDICT_BUILD_TYPE:-RelWithDebInfo}"
build_dir="${URBANDICT_BUILD_DIR:-$here/build}"
read -r -a extra_args <<< "${URBANDICT_CMAKE_ARGS:-}"
read -r -a targets <<< "${URBANDICT_BUILD_TARGETS:-all}"
configure_log="$here/$(basename "$build_dir").configure.log"
cmake -S "$here" -B "$build_dir" -DCMAKE_BUILD_TYPE="$build_type" "${extra_args[@]}" > "$configure_log" 2>&1 \
  || { cat "$configure_log"; exit 1; }
cmake --build "$build_dir" -j"$(nproc)" --target "${targets[@]}"
