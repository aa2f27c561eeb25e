#!/usr/bin/env bash
# The main job on the real sample data: inspect the Prague-Bubenec parcels and buildings, then
# build and write the output layers and the planners' HTML report. Prints where they are.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
"$here/scripts/setup.sh"
cli="$here/build/plugin/cli/urbandict"
out_dir="${URBANDICT_DEMO_OUT:-$here/demo_output}"
mkdir -p "$out_dir"
inputs=(--parcels "$here/sample_gpkg/bubenec.gpkg" --parcels-layer plots
        --buildings "$here/sample_gpkg/bubenec.gpkg" --buildings-layer buildings)

echo "== urbandict inspect (Prague-Bubenec, EPSG:3857) =="
"$cli" inspect "${inputs[@]}" --quiet
echo
echo "== urbandict build --eps 1.0 =="
"$cli" build "${inputs[@]}" --eps 1.0 -o "$out_dir/bubenec.gpkg" --html "$out_dir/bubenec.html" --overwrite
echo
echo "Output layers written to: $out_dir/bubenec.gpkg"
echo "HTML report written to:   $out_dir/bubenec.html"
ogrinfo -ro -q "$out_dir/bubenec.gpkg"
