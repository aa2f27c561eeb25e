#!/usr/bin/env bash
# Installs the Debian 12 packages urbandict needs, only those missing (idempotent), then
# configures and builds into ./build. Used by demo.sh and test.sh; safe to run again.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"

packages=(cmake make g++ pkg-config libgdal-dev gdal-bin libproj-dev proj-bin libgeos-dev
  libgeographiclib-dev libsqlite3-dev libspatialite-dev libsqlite3-mod-spatialite sqlite3
  libgtest-dev libbenchmark-dev libssl-dev nlohmann-json3-dev libcli11-dev libkissfft-dev
  python3-gdal python3-jsonschema
  qgis python3-qgis qgis-providers)  # QGIS 3.22, for the plugin's tests in the real QGIS (about 800 MB)

missing=()
for p in "${packages[@]}"; do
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

build_type="${URBANDICT_BUILD_TYPE:-RelWithDebInfo}"
cmake -S "$here" -B "$here/build" -DCMAKE_BUILD_TYPE="$build_type" > "$here/build.configure.log" 2>&1 \
  || { cat "$here/build.configure.log"; exit 1; }
cmake --build "$here/build" -j"$(nproc)"
