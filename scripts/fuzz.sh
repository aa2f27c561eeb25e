#!/usr/bin/env bash
# Builds one libFuzzer target in ./build-fuzz (clang, ASan + UBSan) and fuzzes it for SECONDS.
#   scripts/fuzz.sh request|geometry|run|vsi|result SECONDS [LIBFUZZER OPTIONS...]
# The corpus it grows is kept in build-fuzz/fuzz-<target>/corpus (the committed seeds in
# tests/fuzz/corpus/<target> are only read); crash, leak and timeout inputs land in
# build-fuzz/fuzz-<target>/crashes. Keep each one found as a regression test: copy it to
# tests/fuzz/regressions/<target>/ (docs/fuzzing-and-sanitizers.md).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
usage() { echo "usage: $0 request|geometry|run|vsi|result SECONDS [LIBFUZZER OPTIONS...]" >&2; exit 2; }
[ $# -ge 2 ] || usage
target="$1"; seconds="$2"; shift 2
case "$target" in request|geometry|run|vsi|result) ;; *) usage ;; esac
[[ "$seconds" =~ ^[0-9]+$ ]] || usage

command -v clang++ > /dev/null || "$here/scripts/setup.sh"  # clang and libFuzzer are in its packages
build="$here/build-fuzz"
if [ ! -f "$build/CMakeCache.txt" ]; then
  launcher=()
  command -v ccache > /dev/null && launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  # Warnings stay on but not errors: the GCC build (CI) is where -Werror holds, and clang's
  # warning set differs.
  cmake -S "$here" -B "$build" -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DURBANDICT_SANITIZER=fuzzer -DURBANDICT_BUILD_BENCHMARKS=OFF -DURBANDICT_WERROR=OFF "${launcher[@]}" > "$here/build-fuzz.configure.log" 2>&1 \
    || { cat "$here/build-fuzz.configure.log"; exit 1; }
fi
cmake --build "$build" -j"$(nproc)" --target "fuzz_$target"

work="$build/fuzz-$target"
mkdir -p "$work/corpus" "$work/crashes"
options=(-max_total_time="$seconds" -print_final_stats=1 -artifact_prefix="$work/crashes/" -rss_limit_mb=2560)
case "$target" in
  request)  options+=(-dict="$here/tests/fuzz/request.dict" -max_len=16384 -timeout=10) ;;
  geometry) options+=(-max_len=4096 -timeout=20) ;;
  run)      options+=(-max_len=1024 -timeout=60) ;;
  vsi)      options+=(-max_len=1025 -timeout=60) ;;
  result)   options+=(-max_len=512 -timeout=60) ;;
esac
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"
# Leaks inside third-party libraries only, each with its reason (the file says which).
export LSAN_OPTIONS="suppressions=$here/tests/sanitizers/lsan.supp:print_suppressions=0:${LSAN_OPTIONS:-}"
cd "$work"  # libFuzzer writes fuzz-*.log files in the working directory
"$build/tests/fuzz/fuzz_$target" "${options[@]}" "$@" "$work/corpus" "$here/tests/fuzz/corpus/$target"
