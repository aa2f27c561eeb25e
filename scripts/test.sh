#!/usr/bin/env bash
# Every test: installs what is missing, builds, and runs the whole suite with CTest.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
"$here/scripts/setup.sh"
ctest --test-dir "$here/build" --output-on-failure -j"$(nproc)" "$@"
