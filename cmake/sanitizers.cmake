# Sanitizer and fuzzing builds, each in its own build directory (docs/fuzzing-and-sanitizers.md):
#   -DURBANDICT_SANITIZER=address  ASan + UBSan, any undefined behaviour stops the program
#                                  (scripts/test.sh --asan, build-asan/)
#   -DURBANDICT_SANITIZER=thread   TSan (scripts/test.sh --tsan, build-tsan/)
#   -DURBANDICT_SANITIZER=fuzzer   clang only: everything instrumented for libFuzzer with ASan +
#                                  UBSan, and the fuzz targets of tests/fuzz (scripts/fuzz.sh, build-fuzz/)
# The flags go on every target of the project, so the engine, the library, the CLI and the tests
# are all instrumented; the third-party libraries (GDAL, PROJ, GEOS, QGIS...) are Debian's, not.
set(URBANDICT_SANITIZER "" CACHE STRING "Sanitizer build: empty (none), address, thread or fuzzer")
set_property(CACHE URBANDICT_SANITIZER PROPERTY STRINGS "" address thread fuzzer)

# Environment for the tests whose executable is not ours (Debian's Python and QGIS loading
# liburbandict.so): the sanitizer runtime has to be loaded first, before the interpreter's own
# allocations, or ASan refuses to start (and TSan misses them).
set(URBANDICT_SANITIZER_TEST_ENV "")
# ... and, under ASan, no leak check at their exit: LeakSanitizer then reports what Python,
# PyQt, QGIS and even bash and mktemp leave allocated on purpose at exit (megabytes, none of it
# ours), and turns their exit status into 1. Our code's leaks are checked by the C++ tests,
# which link the engine and the library directly and run with detect_leaks=1.
# (An ENVIRONMENT_MODIFICATION entry: it appends to the ASAN_OPTIONS scripts/test.sh sets.)
set(URBANDICT_SANITIZER_HOST_ENV_MODIFICATION "")

set(ud_undefined -fsanitize=undefined -fno-sanitize-recover=undefined)
if(URBANDICT_SANITIZER STREQUAL "address")
  add_compile_options(-fsanitize=address ${ud_undefined} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address ${ud_undefined})
  set(ud_runtimes libasan.so libubsan.so)
  set(URBANDICT_SANITIZER_HOST_ENV_MODIFICATION "ASAN_OPTIONS=string_append::detect_leaks=0")
elseif(URBANDICT_SANITIZER STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
  set(ud_runtimes libtsan.so)
elseif(URBANDICT_SANITIZER STREQUAL "fuzzer")
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "URBANDICT_SANITIZER=fuzzer needs clang (libFuzzer): configure with "
                        "-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # fuzzer-no-link: coverage instrumentation everywhere; only the fuzz targets link libFuzzer's
  # main (tests/fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link,address ${ud_undefined} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address ${ud_undefined})
elseif(NOT URBANDICT_SANITIZER STREQUAL "")
  message(FATAL_ERROR "URBANDICT_SANITIZER must be empty, address, thread or fuzzer, not '${URBANDICT_SANITIZER}'")
endif()

# GCC 12 with the sanitizers' instrumentation reports -Wmaybe-uninitialized inside libstdc++'s
# own <regex> (std::function in regex_automaton.h), which a warnings-as-errors build then
# refuses; GCC documents that the sanitizers make this warning give false positives. The plain
# build keeps the warning.
if(URBANDICT_SANITIZER MATCHES "^(address|thread)$" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-Wno-maybe-uninitialized)
endif()

# The kernels' target_clones resolvers run during relocation, before a sanitizer's runtime is up:
# sanitized builds keep one plain version (similarity/align.cpp, batch.cpp). GCC says so with
# __SANITIZE_ADDRESS__ / __SANITIZE_THREAD__; clang 14 does not, so the fuzzer build says it.
if(URBANDICT_SANITIZER STREQUAL "fuzzer")
  add_compile_definitions(URBANDICT_SANITIZED=1)
endif()

if(DEFINED ud_runtimes AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(preload "")
  foreach(runtime IN LISTS ud_runtimes)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=${runtime}
                    OUTPUT_VARIABLE path OUTPUT_STRIP_TRAILING_WHITESPACE)
    file(REAL_PATH "${path}" path)
    list(APPEND preload "${path}")
  endforeach()
  string(REPLACE ";" ":" preload "${preload}")
  set(URBANDICT_SANITIZER_TEST_ENV "LD_PRELOAD=${preload}")
endif()
