#!/usr/bin/env bash
# Installs the build into a temporary prefix and uses it as an outside project would: the CLI,
# a C program found through find_package(urbandict) and through pkg-config, the Python binding;
# and checks that the installed library exports only the C ABI.
#   install_test.sh BUILD_DIR SOURCE_DIR SCRATCH_DIR
set -euo pipefail
# A sanitizer build preloads its runtime here (tests/qgis/CMakeLists.txt). Only the programs that
# load our instrumented library get it: not cmake, make and the compiler, whose own code ASan's
# strict string checks stop on (GNU make's strndup, in the first --asan run).
preload="${LD_PRELOAD:-}"
unset LD_PRELOAD
build="$1"; source="$2"; scratch="$3"
mkdir -p "$scratch"
work="$(mktemp -d "$scratch/install-XXXXXX")"
trap 'rm -rf "$work"' EXIT
prefix="$work/prefix"
sample="$source/sample_gpkg/bubenec.gpkg"
fail() { echo "FAIL: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$prefix" > "$work/install.log" || { cat "$work/install.log"; fail "cmake --install"; }
libdir="$(cd "$prefix" && ls -d lib*/ | head -1)"; libdir="${libdir%/}"
pc="$(find "$prefix" -name urbandict.pc)"
config="$(find "$prefix" -name urbandictConfig.cmake)"
for f in "$prefix/bin/urbandict" "$prefix/include/urbandict.h" "$pc" "$config" \
         "$prefix/$libdir/liburbandict.so" "$prefix/$libdir/liburbandict.so.1" \
         "$prefix/lib/python3/dist-packages/urbandict.py"; do
  [ -e "$f" ] || fail "not installed: $f"
done

# Only ud_ symbols are defined and exported by the installed library.
others="$(nm -D --defined-only "$prefix/$libdir/liburbandict.so.1" | awk '$2 ~ /[A-Z]/ {print $3}' | grep -v '^ud_' || true)"
[ -z "$others" ] || fail "liburbandict exports more than ud_*: $others"
nm -D --defined-only "$prefix/$libdir/liburbandict.so.1" | grep -q ' T ud_run$' || fail "ud_run is not exported"

# The installed CLI finds the installed library (its RUNPATH), with no variable set.
env -u LD_LIBRARY_PATH LD_PRELOAD="$preload" "$prefix/bin/urbandict" inspect -q --parcels "$sample" --parcels-layer plots > "$work/cli.txt" \
  || fail "installed CLI: $(cat "$work/cli.txt")"
used="$(ldd "$prefix/bin/urbandict" | awk '$1 == "liburbandict.so.1" {print $3}')"
[ "$(realpath "$used")" = "$(realpath "$prefix/$libdir/liburbandict.so.1")" ] \
  || fail "installed CLI uses '$used', not the installed library"

# find_package(urbandict)
cmake -S "$source/tests/unit/capi/consumer" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_BUILD_RPATH="$prefix/$libdir" > "$work/consumer.log" 2>&1 || { cat "$work/consumer.log"; fail "find_package consumer: configure"; }
cmake --build "$work/consumer" > "$work/consumer-build.log" 2>&1 || { cat "$work/consumer-build.log"; fail "find_package consumer: build"; }
out="$(LD_PRELOAD="$preload" "$work/consumer/consumer" "$sample")" || fail "find_package consumer: run"
[ "$out" = "urbandict 0.1.0: report ok" ] || fail "find_package consumer printed '$out'"

# pkg-config
export PKG_CONFIG_PATH="$(dirname "$pc")"
[ "$(pkg-config --modversion urbandict)" = "0.1.0" ] || fail "pkg-config --modversion"
# shellcheck disable=SC2046
cc -std=c99 -Wall -Werror "$source/tests/unit/capi/consumer/consumer.c" $(pkg-config --cflags --libs urbandict) \
  -Wl,-rpath,"$prefix/$libdir" -o "$work/pc_consumer" || fail "pkg-config consumer: compile"
out="$(LD_PRELOAD="$preload" "$work/pc_consumer" "$sample")" || fail "pkg-config consumer: run"
[ "$out" = "urbandict 0.1.0: report ok" ] || fail "pkg-config consumer printed '$out'"

# The installed Python binding finds the installed library through the prefix written into it.
out="$(cd "$work" && env -u URBANDICT_LIBRARY -u LD_LIBRARY_PATH LD_PRELOAD="$preload" PYTHONPATH="$prefix/lib/python3/dist-packages" \
  /usr/bin/python3 -c 'import urbandict; print(urbandict.library_path()); print(urbandict.version())')" \
  || fail "installed Python binding"
[ "$out" = "$prefix/$libdir/liburbandict.so.1
0.1.0" ] || fail "installed Python binding loaded: $out"

echo "install test ok: $prefix ($libdir)"
