# Warnings on and clean: every target of ours links urbandict_warnings.
add_library(urbandict_warnings INTERFACE)
target_compile_options(urbandict_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion>
  $<$<COMPILE_LANGUAGE:C>:-Wall -Wextra -Wpedantic>)
option(URBANDICT_WERROR "Treat warnings as errors" ON)
if(URBANDICT_WERROR)
  target_compile_options(urbandict_warnings INTERFACE -Werror)
endif()
