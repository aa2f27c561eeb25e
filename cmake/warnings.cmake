# Warnings on and clean: every target of ours links urbandict_warnings.
add_library(urbandict_warnings INTERFACE)
target_compile_options(urbandict_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion>
  $<$<COMPILE_LANGUAGE:C>:-Wall -Wextra -Wpedantic>
  # GCC 12's -Wrestrict is wrong about libstdc++'s own std::string code at -O3 (Release): it
  # reports an overlapping memcpy inside operator+(const char*, std::string&&), on lines as plain
  # as `"." + name + ".partial-"` (GCC bugs 105329, 105651; seen with Debian 12's GCC 12.2, in
  # several of our files). Rewriting each such concatenation would only work around the
  # compiler's bug one line at a time; the warning stays on for every other compiler.
  $<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_GREATER_EQUAL:$<CXX_COMPILER_VERSION>,12>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-restrict>
  # And at -O3 it reports a std::string inside a std::variant built from an initializer list
  # (our output_row fields) as "may be used uninitialized" (seen in synthesize_run.cpp): in a
  # Release build with GCC 12 that warning is shown but does not stop the build.
  $<$<AND:$<CONFIG:Release>,$<CXX_COMPILER_ID:GNU>,$<VERSION_GREATER_EQUAL:$<CXX_COMPILER_VERSION>,12>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-error=maybe-uninitialized>)
# Warnings as errors is for developers and CI (scripts/test.sh turns it on): a user's or a
# packager's compiler may warn where ours does not (GCC 12's false -Wrestrict in Release was
# one), and a warning must not stop their build.
option(URBANDICT_WERROR "Treat warnings as errors (developers and CI)" OFF)
if(URBANDICT_WERROR)
  target_compile_options(urbandict_warnings INTERFACE -Werror)
endif()
