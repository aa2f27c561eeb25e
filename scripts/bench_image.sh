#!/usr/bin/env bash
# The rebuilt orthophoto against gdalwarp of the same raster onto the same grid, in one run.
#
#   scripts/bench_image.sh [ROUNDS]      # default 5 rounds
#
# Builds the Atlanta scene's dictionary once (sample_gpkg/atlanta.gpkg, eps 4 m: 2 words; and
# eps 0.001: every building its own word), then times, alternating in each round so that the
# machine's load falls on both alike:
#   gdalwarp  gdalwarp -r bilinear -of COG -co COMPRESS=DEFLATE atlanta.tif (the same grid, the
#             same output format): resampling and writing the whole raster
#   ortho     urbandict export --format ortho --raster atlanta.tif (reading the result, cutting
#             the atlas, rebuilding the footprints, measuring PSNR and SSIM, and writing the
#             rebuilt COG, the atlas and the original's footprints as COGs to weigh them)
# and prints the median seconds of each and their ratio.
#
# Environment: URBANDICT_CLI (default build/plugin/cli/urbandict), URBANDICT_BENCH_DIR
# (default /tmp/urbandict-bench-image).
set -euo pipefail

here="$(cd "$(dirname "$0")/.." && pwd)"
cli="${URBANDICT_CLI:-$here/build/plugin/cli/urbandict}"
bench="${URBANDICT_BENCH_DIR:-/tmp/urbandict-bench-image}"
rounds="${1:-5}"
raster="$here/sample_gpkg/atlanta.tif"
mkdir -p "$bench"

seconds() {  # seconds of wall time a command takes
  local start end
  start=$(date +%s.%N)
  "$@" > /dev/null 2>&1
  end=$(date +%s.%N)
  awk -v s="$start" -v e="$end" 'BEGIN { print e - s }'
}
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }

printf '%-10s %8s %10s %10s %7s\n' "eps" "words" "gdalwarp s" "ortho s" "ratio"
for eps in 4 0.001; do
  result="$bench/atlanta-$eps.gpkg"
  "$cli" build -q --buildings "$here/sample_gpkg/atlanta.gpkg" --eps "$eps" -o "$result" --overwrite > /dev/null
  warp=() ortho=()
  for _ in $(seq "$rounds"); do
    warp+=("$(seconds gdalwarp -q -overwrite -r bilinear -of COG -co COMPRESS=DEFLATE "$raster" "$bench/warped.tif")")
    ortho+=("$(seconds "$cli" export -q --overwrite --result "$result" --format ortho --raster "$raster" -o "$bench/rebuilt.tif")")
  done
  words=$("$cli" export -q --json --overwrite --result "$result" --format ortho --raster "$raster" -o "$bench/rebuilt.tif" |
    /usr/bin/python3 -c 'import json, sys; print(json.load(sys.stdin)["export"]["image"]["words"])')
  w=$(printf '%s\n' "${warp[@]}" | median)
  o=$(printf '%s\n' "${ortho[@]}" | median)
  printf '%-10s %8s %10.3f %10.3f %7.2f\n' "$eps" "$words" "$w" "$o" "$(awk -v o="$o" -v w="$w" 'BEGIN { print o / w }')"
done
