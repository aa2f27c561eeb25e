# The schemas in schemas/v1 are the single declaration of every parameter and output field.
# They are compiled into the engine so the library, the CLI and the QGIS provider (through
# ud_algorithms_json) all read the same text, and no install step can make them disagree.
function(urbandict_embed_schemas target)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/embedded_schemas.cpp)
  set(names)
  foreach(file IN LISTS ARGN)
    get_filename_component(name ${file} NAME)
    list(APPEND names ${name})
  endforeach()
  # A CMake list would be split into several arguments on the command line: pass it joined.
  string(REPLACE ";" "|" joined "${ARGN}")
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DOUT=${out} "-DFILES=${joined}"
            -P ${PROJECT_SOURCE_DIR}/cmake/embed_schemas_script.cmake
    DEPENDS ${ARGN} ${PROJECT_SOURCE_DIR}/cmake/embed_schemas_script.cmake
    COMMENT "Embedding schemas: ${names}"
    VERBATIM)
  target_sources(${target} PRIVATE ${out})
endfunction()
