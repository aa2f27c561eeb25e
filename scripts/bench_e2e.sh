#!/usr/bin/env bash
# End-to-end benchmark of the urbandict CLI on big tiled cities made of real shapes.
#
#   scripts/bench_e2e.sh [--results] [SIZE...]   # default sizes: 10000 100000 (parcels)
#
# --results also appends the run (its rows, the machine, the load) to bench/results/<commit>.json
# through scripts/bench_results.py (URBANDICT_BENCH_RESULTS names another folder).
#
# For each SIZE, makes (once, cached) a city of SIZE parcels by tiling rotated, translated copies
# of the real Prague-Bubenec block (sample_gpkg/bubenec.gpkg, layers plots + buildings) with
# scripts/make_tiled_city.py, then times, in the same run and on the same input:
#   ogr2ogr  ogr2ogr -f GPKG copy of both layers: the I/O floor (read + write a GeoPackage)
#   inspect  urbandict inspect -q
#   build    urbandict build -q --eps 1 -o ... --overwrite
# under GNU time (elapsed seconds, peak RSS), and prints a table with the ratio to ogr2ogr.
#
# Environment:
#   URBANDICT_BENCH_DIR  cache and output folder (default /tmp/urbandict-bench)
#   URBANDICT_CLI        the CLI to time (default build/plugin/cli/urbandict)
#   URBANDICT_BENCH_EPS  --eps for build (default 1)
#   URBANDICT_BENCH_LAYERS  "plots,buildings" (default) or "plots": the plots alone, for both the
#                        copy and the build (the dictionary at scale in docs/benchmarks.md)
#   URBANDICT_BENCH_DISTORT  D: a diverse city, each copy stretched and sheared (make_tiled_city.py
#                        --distort D; default 0, copies alike)
#   URBANDICT_BENCH_PARTITION  N: also time build --partition-size N on the same input (step
#                        "partitioned"), beside the build of the whole layer; "only": that alone
# Logs of every step are kept in $URBANDICT_BENCH_DIR/logs/.
set -euo pipefail

here="$(cd "$(dirname "$0")/.." && pwd)"
cli="${URBANDICT_CLI:-$here/build/plugin/cli/urbandict}"
bench="${URBANDICT_BENCH_DIR:-/tmp/urbandict-bench}"
eps="${URBANDICT_BENCH_EPS:-1}"
layers="${URBANDICT_BENCH_LAYERS:-plots,buildings}"
partition="${URBANDICT_BENCH_PARTITION:-}"
distort="${URBANDICT_BENCH_DISTORT:-0}"
whole=1
if [[ "$partition" == only:* ]]; then whole=0; partition="${partition#only:}"; fi
[[ -z "$partition" || "$partition" =~ ^[1-9][0-9]*$ ]] || { echo "bench_e2e: URBANDICT_BENCH_PARTITION is '$partition', not N or only:N" >&2; exit 2; }
case "$layers" in
  plots,buildings | plots) ;;
  *) echo "bench_e2e: URBANDICT_BENCH_LAYERS is '$layers', not 'plots,buildings' or 'plots'" >&2; exit 2 ;;
esac
src="$here/sample_gpkg/bubenec.gpkg"
tiler="$here/scripts/make_tiled_city.py"
seed=1

results=0
sizes=()
for arg in "$@"; do
  case "$arg" in
    --results) results=1 ;;
    *) sizes+=("$arg") ;;
  esac
done
[ "${#sizes[@]}" -gt 0 ] || sizes=(10000 100000)
for n in "${sizes[@]}"; do
  [[ "$n" =~ ^[1-9][0-9]*$ ]] || { echo "bench_e2e: size '$n' is not a positive integer" >&2; exit 2; }
done

# GNU time (the shell keyword `time` cannot report the peak RSS).
gnu_time=/usr/bin/time
if [ ! -x "$gnu_time" ]; then
  if [ "$(id -u)" = 0 ]; then
    echo "bench_e2e: installing GNU time (apt-get install time)" >&2
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq time >/dev/null
  else
    echo "bench_e2e: /usr/bin/time (GNU time) is missing: apt-get install time" >&2
    exit 1
  fi
fi
command -v ogr2ogr >/dev/null || { echo "bench_e2e: ogr2ogr is missing (apt-get install gdal-bin)" >&2; exit 1; }
/usr/bin/python3 -c 'from osgeo import ogr' 2>/dev/null ||
  { echo "bench_e2e: /usr/bin/python3 lacks the GDAL bindings (apt-get install python3-gdal)" >&2; exit 1; }

# The CLI may be briefly missing while someone rebuilds it: wait up to 5 minutes.
for _ in $(seq 60); do [ -x "$cli" ] && break; sleep 5; done
[ -x "$cli" ] || { echo "bench_e2e: $cli is missing (build it first: ./scripts/test.sh)" >&2; exit 1; }

mkdir -p "$bench/cities" "$bench/out" "$bench/logs"

# Cached cities are keyed by the tiler, the source and the seed, so a change to either remakes them.
key="$(cat "$tiler" "$src" | sha256sum | cut -c1-10)-s$seed"

# The binaries timed: the CLI and the engine library it loads (others may rebuild them meanwhile).
binaries_id() {
  local lib
  lib="$(ldd "$cli" 2>/dev/null | awk '/liburbandict/ {print $3; exit}')"
  [ -n "$lib" ] && lib="$(readlink -f "$lib")"
  echo "cli $(sha256sum "$cli" | cut -c1-12)${lib:+, $(basename "$lib") $(sha256sum "$lib" | cut -c1-12) built $(date -u -r "$lib" '+%H:%M:%S UTC')}"
}
binaries="$(binaries_id)"

cpu="$(grep -m1 '^model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')"
commit="$(git -C "$here" rev-parse --short HEAD 2>/dev/null || echo unknown)"
if [ -n "$(git -C "$here" status --porcelain --untracked-files=no 2>/dev/null)" ]; then
  commit="$commit (working tree has uncommitted changes)"
fi
echo "urbandict end-to-end benchmark"
echo "  date     $(date -u '+%Y-%m-%d %H:%M UTC')"
echo "  commit   $commit"
echo "  cli      $cli ($("$cli" --version 2>/dev/null | head -1))"
echo "  binaries $binaries"
echo "  gdal     $(ogr2ogr --version | head -1)"
echo "  machine  $(nproc) cores, ${cpu:-unknown CPU}, $(awk '/MemTotal/ {printf "%.0f GiB RAM", $2/1048576}' /proc/meminfo)"
echo "  load     $(cut -d' ' -f1-3 /proc/loadavg) (1/5/15 min) at start"
echo "  input    tiled copies of real Prague-Bubenec shapes ($src), EPSG:32633, seed $seed, distort $distort, layers $layers"
echo "  cache    $bench"
echo

# run NAME LOG CMD...: runs CMD under GNU time; sets t_sec, t_kb. Fails loudly with the log tail.
run() {
  local name="$1" log="$2"
  shift 2
  local tf
  tf="$(mktemp)"
  local try
  for try in 1 2 3 4; do
    "$gnu_time" -f '%e %M' -o "$tf" "$@" >"$log" 2>&1 && break
    # A rebuild in progress (binary or library briefly missing or half-written): wait, retry.
    if [ "$try" -lt 4 ] && { [ ! -x "$1" ] || grep -q 'error while loading shared libraries' "$log"; }; then
      echo "bench_e2e: $name: the binaries look mid-rebuild; retrying in 60 s" >&2
      sleep 60
      continue
    fi
    echo "bench_e2e: $name failed; last lines of $log:" >&2
    tail -n 20 "$log" >&2
    rm -f "$tf"
    exit 1
  done
  read -r t_sec t_kb < <(tail -n 1 "$tf")
  rm -f "$tf"
}

rows=()
for n in "${sizes[@]}"; do
  city="$bench/cities/bubenec-tiled-$n-$key.gpkg"
  [ "$distort" = 0 ] || city="$bench/cities/bubenec-tiled-$n-$key-d$distort.gpkg"
  if [ ! -f "$city" ]; then
    echo "making $city ..." >&2
    /usr/bin/python3 "$tiler" "$src" --layer plots --buildings-layer buildings \
      --parcels "$n" --seed "$seed" --distort "$distort" -o "$city" 2>&1 | sed 's/^/  /' >&2
  fi
  inputs=(--parcels "$city" --parcels-layer plots)
  copied=(plots)
  if [ "$layers" = plots,buildings ]; then
    inputs+=(--buildings "$city" --buildings-layer buildings)
    copied+=(buildings)
  fi

  echo "size $n: ogr2ogr ..." >&2
  copy="$bench/out/ogr2ogr-$n.gpkg"
  rm -f "$copy"
  run ogr2ogr "$bench/logs/ogr2ogr-$n.log" ogr2ogr -f GPKG "$copy" "$city" "${copied[@]}"
  o_sec="$t_sec"
  rows+=("$n ogr2ogr $t_sec $t_kb")

  echo "size $n: urbandict inspect ..." >&2
  run inspect "$bench/logs/inspect-$n.log" "$cli" inspect "${inputs[@]}" -q
  rows+=("$n inspect $t_sec $t_kb")

  if [ "$whole" = 1 ]; then
    echo "size $n: urbandict build ..." >&2
    run build "$bench/logs/build-$n.log" "$cli" build "${inputs[@]}" -q --eps "$eps" \
      -o "$bench/out/build-$n.gpkg" --overwrite
    rows+=("$n build $t_sec $t_kb")
    echo "  ogr2ogr ${o_sec}s, build ${t_sec}s" >&2
  fi
  if [ -n "$partition" ]; then
    echo "size $n: urbandict build --partition-size $partition ..." >&2
    run partitioned "$bench/logs/partitioned-$n.log" "$cli" build "${inputs[@]}" -q --eps "$eps" --partition-size "$partition" \
      -o "$bench/out/partitioned-$n.gpkg" --overwrite
    rows+=("$n partitioned $t_sec $t_kb")
    echo "  partitioned ${t_sec}s, $((t_kb / 1024)) MB" >&2
  fi
done

# x ogr2ogr: seconds over ogr2ogr's seconds on the same input. Extra RSS per parcel: (peak RSS -
# ogr2ogr's peak RSS) / parcels; ogr2ogr streams, so its peak is about the GDAL baseline and the
# difference is what the step holds per parcel (parcel + its buildings).
echo "| parcels | step | seconds | x ogr2ogr | peak RSS MB | extra RSS KB / parcel |"
echo "|--------:|------|--------:|----------:|------------:|----------------------:|"
for r in "${rows[@]}"; do
  read -r n step sec kb <<<"$r"
  base="" base_kb=""
  for q in "${rows[@]}"; do
    read -r qn qstep qsec qkb <<<"$q"
    if [ "$qn" = "$n" ] && [ "$qstep" = ogr2ogr ]; then base="$qsec" base_kb="$qkb"; fi
  done
  awk -v n="$n" -v step="$step" -v sec="$sec" -v kb="$kb" -v base="$base" -v base_kb="$base_kb" 'BEGIN {
    ratio = (base > 0) ? sprintf("%.1f", sec / base) : "-"
    extra = (step == "ogr2ogr") ? "-" : sprintf("%.2f", (kb - base_kb) / n)
    printf "| %d | %s | %.2f | %s | %.1f | %s |\n", n, step, sec, ratio, kb / 1024, extra
  }'
done
echo
if [ "$(binaries_id)" != "$binaries" ]; then
  echo "WARNING: the CLI or liburbandict changed during the run (rebuilt meanwhile): now $(binaries_id)"
fi
echo "load $(cut -d' ' -f1-3 /proc/loadavg) (1/5/15 min) at end; logs in $bench/logs, outputs in $bench/out"
if [ "$results" = 1 ]; then
  rows_file="$(mktemp)"
  printf '%s\n' "${rows[@]}" >"$rows_file"
  written="$(URBANDICT_CLI="$cli" URBANDICT_BENCH_BINARIES="$binaries" URBANDICT_BENCH_LAYERS="$layers" URBANDICT_BENCH_EPS="$eps" \
    /usr/bin/python3 "$here/scripts/bench_results.py" e2e "$rows_file" "${sizes[@]}")"
  rm -f "$rows_file"
  echo "raw run appended to $written"
fi
