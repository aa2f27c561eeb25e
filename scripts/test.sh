#!/usr/bin/env bash
# Every test: installs what is missing, builds, and runs the whole suite with CTest.
#   scripts/test.sh [CTEST ARGS...]         the CI run: ./build, the whole suite (and a Release
#                                           compile in ./build-release), warnings as errors
#   scripts/test.sh --asan [CTEST ARGS...]  the whole suite under ASan + UBSan, in ./build-asan
#   scripts/test.sh --tsan [CTEST ARGS...]  the concurrency tests under TSan, in ./build-tsan
# (docs/fuzzing-and-sanitizers.md: what they cover, how long they take, what they found.)
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
case "${1:-}" in
  --asan|--tsan) ;;
  *)
    # CI holds the code to no warnings: -Werror here, off by default for everyone else.
    URBANDICT_CMAKE_ARGS="-DURBANDICT_WERROR=ON ${URBANDICT_CMAKE_ARGS:-}" "$here/scripts/setup.sh"
    # And the Release build users and packagers make (its optimiser warns where -O2 -g does
    # not): compiled with -Werror in ./build-release, the library and the CLI only.
    URBANDICT_BUILD_DIR="$here/build-release" URBANDICT_BUILD_TYPE=Release URBANDICT_CMAKE_ARGS="-DURBANDICT_WERROR=ON" \
      URBANDICT_BUILD_TARGETS="urbandict_cli urbandict" "$here/scripts/setup.sh"
    ctest --test-dir "$here/build" --output-on-failure -j"$(nproc)" "$@"
    exit ;;
esac

mode="$1"; shift
supp="$here/tests/sanitizers"
# Our code is compiled in; the third-party libraries are Debian's builds. Reports stop the test
# (halt_on_error / exitcode) and carry full stacks; the suppression files name only
# third-party code, each entry with the reason it is there.
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$supp/ubsan.supp"
if [ "$mode" = --asan ]; then
  build="$here/build-asan"
  export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:strict_string_checks=1:check_initialization_order=1:detect_odr_violation=0"
  export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
  URBANDICT_BUILD_DIR="$build" URBANDICT_CMAKE_ARGS="-DURBANDICT_SANITIZER=address -DURBANDICT_BUILD_BENCHMARKS=OFF" \
    "$here/scripts/setup.sh"
  # The sanitizers make everything 2-5 times slower: the per-test timeouts are raised with them.
  ctest --test-dir "$build" --output-on-failure -j"$(nproc)" --timeout 1500 "$@"
else
  build="$here/build-tsan"
  export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$supp/tsan.supp"
  URBANDICT_BUILD_DIR="$build" URBANDICT_CMAKE_ARGS="-DURBANDICT_SANITIZER=thread -DURBANDICT_BUILD_BENCHMARKS=OFF" \
    URBANDICT_BUILD_TARGETS="urbandict_unit_tests urbandict_integration_tests urbandict_e2e_tests urbandict_cli urbandict" "$here/scripts/setup.sh"
  # The tests that run work on several threads: the k-nearest search (its own threads), the
  # assembly of structures (parallel_for_with, a PROJ and GEOS context per thread), the
  # dictionary's discovery and the build pipeline (parallel_for), cancelling from another thread
  # and two contexts in two threads through the C ABI, and the CLI builds (which use every core).
  concurrency='^(Neighbours|Dictionary|CApi|Structures)\.|^Cli\.(Build|SameInputSameBytes|NeighboursOfOneStructure|CompareTwoStructures)'
  # TSan's fixed memory layout does not fit this kernel's address-space randomisation: without
  # it (setarch -R, inherited by every test) TSan stops with "unexpected memory mapping".
  setarch "$(uname -m)" -R ctest --test-dir "$build" --output-on-failure -j"$(nproc)" --timeout 1500 -R "$concurrency" "$@"
fi
