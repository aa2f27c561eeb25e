#!/usr/bin/env bash
# The test readers of the 3D exports, from the npm registry: the Khronos glTF-Validator and
# three.js (a renderer's glTF loader, with EXT_mesh_gpu_instancing). Installed once into a
# cache directory (pinned versions; again only when missing), under a lock so parallel tests
# share one install. Prints the node_modules directory to give as NODE_PATH.
set -euo pipefail
cache="${URBANDICT_NPM_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/urbandict/npm-test-tools}"
packages=(gltf-validator@2.0.0-dev.3.10 three@0.160.0)
command -v npm > /dev/null || { echo "npm is missing: apt-get install nodejs npm (scripts/setup.sh does)" >&2; exit 1; }
mkdir -p "$cache"
installed() {
  for p in "${packages[@]}"; do
    local name="${p%@*}" version="${p##*@}"
    grep -q "\"version\": \"$version\"" "$cache/node_modules/$name/package.json" 2> /dev/null || return 1
  done
}
(
  flock 9
  if ! installed; then
    npm install --prefix "$cache" --no-audit --no-fund --loglevel=error "${packages[@]}" >&2
    installed || { echo "npm did not install ${packages[*]} into $cache" >&2; exit 1; }
  fi
) 9> "$cache/.lock"
echo "$cache/node_modules"
