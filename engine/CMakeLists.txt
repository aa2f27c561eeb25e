# The engine: the pipeline's stages, in folders that are its namespaces. No GIS host is known here.
configure_file(core/version.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/version.cpp @ONLY)

# Each algorithm's parameters as a struct, generated from the schema that declares them, into
# the build tree: the schema stays the one declaration, and no committed copy can go stale.
set(urbandict_parameters_hpp ${CMAKE_CURRENT_BINARY_DIR}/generated/run/algorithms/parameters.hpp)
add_custom_command(OUTPUT ${urbandict_parameters_hpp}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/generated/run/algorithms
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/generate_parameters.py
          ${PROJECT_SOURCE_DIR}/schemas/v1/algorithms.json ${urbandict_parameters_hpp}
  DEPENDS ${PROJECT_SOURCE_DIR}/scripts/generate_parameters.py ${PROJECT_SOURCE_DIR}/schemas/v1/algorithms.json
  COMMENT "Generating run/algorithms/parameters.hpp from schemas/v1/algorithms.json"
  VERBATIM)

add_library(urbandict_engine STATIC
  core/log.cpp
  core/progress.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/version.cpp
  request/json_check.cpp
  request/request.cpp
  io/crs.cpp
  io/fingerprint.cpp
  io/gdal_errors.cpp
  io/layer_writer.cpp
  io/layer_styles.cpp
  io/qgis_project.cpp
  io/file_output.cpp
  io/checked_vsi.cpp
  io/raster_source.cpp
  io/input_paths.cpp
  io/result_source.cpp
  io/vector_source.cpp
  geom/geos.cpp
  geom/metric_frame.cpp
  geom/repair.cpp
  geom/structures.cpp
  similarity/signature.cpp
  similarity/align.cpp
  similarity/spectra.cpp
  similarity/batch.cpp
  similarity/image_signature.cpp
  similarity/neighbours.cpp
  similarity/candidate_index.cpp
  similarity/detail/exact_search.cpp
  similarity/detail/kd_tree.cpp
  similarity/detail/size_window.cpp
  similarity/detail/spectral_bounds.cpp
  similarity/sampled_error.cpp
  dictionary/sites.cpp
  dictionary/cover.cpp
  dictionary/iterated_cover.cpp
  dictionary/discover.cpp
  dictionary/detail/cover_choice.cpp
  dictionary/detail/cover_mending.cpp
  dictionary/detail/cover_scan.cpp
  dictionary/detail/families.cpp
  dictionary/detail/pair_cache.cpp
  dictionary/detail/queue.cpp
  dictionary/detail/word_assignment.cpp
  dictionary/detail/word_cover.cpp
  dictionary/acquisition.cpp
  dictionary/merge.cpp
  partition/plan.cpp
  reconstruct/placement.cpp
  export/staged_output.cpp
  export/result_layers.cpp
  export/vector_export.cpp
  export/city_model.cpp
  export/cityjson.cpp
  export/gltf.cpp
  export/roof_texture.cpp
  export/atlas.cpp
  export/cog.cpp
  export/ground_frames.cpp
  export/image_error.cpp
  export/ortho_rebuild.cpp
  export/raster_window.cpp
  ${urbandict_parameters_hpp}
  run/run.cpp
  run/steps.cpp
  run/results.cpp
  run/partitioned_build.cpp
  run/partition_state.cpp
  run/partitioned_clusters.cpp
  run/partitioned_layers.cpp
  run/algorithms/registry.cpp
  run/algorithms/inspect.cpp
  run/algorithms/build.cpp
  run/algorithms/cut.cpp
  run/algorithms/compare.cpp
  run/algorithms/neighbours.cpp
  run/algorithms/export.cpp
  run/algorithms/report.cpp
  run/algorithms/synthesize.cpp
  run/build_progress.cpp
  run/similarity_run.cpp
  run/dictionary_run.cpp
  run/dictionary_options.cpp
  run/dictionary_instances.cpp
  run/dictionary_rows.cpp
  run/dictionary_metrics.cpp
  run/cut_run.cpp
  run/export_run.cpp
  run/report_run.cpp
  report/html_report.cpp
  run/synthesize_run.cpp
  synthesize/synthesize.cpp)
add_library(urbandict::engine ALIAS urbandict_engine)
# The default QGIS styles of the output layers: styles.json and the templates it names.
file(GLOB layer_style_files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/schemas/v1/styles/*)
urbandict_embed_schemas(urbandict_engine
  ${layer_style_files}
  ${PROJECT_SOURCE_DIR}/schemas/v1/algorithms.json
  ${PROJECT_SOURCE_DIR}/schemas/v1/request.schema.json
  ${PROJECT_SOURCE_DIR}/schemas/v1/report.schema.json
  ${PROJECT_SOURCE_DIR}/schemas/v1/layers.json)
target_include_directories(urbandict_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(urbandict_engine
  PUBLIC nlohmann_json::nlohmann_json GEOS::geos_c PROJ::proj GeographicLib::GeographicLib
  PRIVATE GDAL::GDAL SQLite::SQLite3 OpenSSL::Crypto kissfft::kissfft urbandict_warnings)
# The engine's tests use GDAL directly too.
target_link_libraries(urbandict_engine INTERFACE GDAL::GDAL)

# The batched rotation search is the hot kernel: let GCC vectorise it fully (-O3) and fuse its
# multiply-adds (ISO C++ mode turns contraction off by default). Its target_clones pick AVX-512,
# AVX2 or plain x86-64 at load time; results are the same run to run on one machine.
# batch.cpp also without errno for std::sqrt, so the magnitudes' square roots vectorise (sqrt is
# correctly rounded either way: the same bits).
set_source_files_properties(similarity/batch.cpp PROPERTIES COMPILE_OPTIONS "-O3;-ffp-contract=fast;-fno-math-errno")
set_source_files_properties(similarity/align.cpp PROPERTIES COMPILE_OPTIONS "-O3;-ffp-contract=fast")
set_source_files_properties(similarity/spectra.cpp PROPERTIES COMPILE_OPTIONS "-O3;-ffp-contract=fast")  # split from align.cpp, built as it was
