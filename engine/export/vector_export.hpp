#pragma once
// The result's layers in the formats planners open, through OGR's own drivers: GeoPackage,
// Shapefile, GeoJSON and CSV (geometry as WKT). CRS, field types and values are kept; a
// Shapefile's field names are shortened to its 10 characters by one stated table.
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/progress.hpp"
#include "export/staged_output.hpp"

namespace urbandict::exporting {

enum class vector_format { gpkg, shapefile, geojson, csv };

// The 10-character Shapefile name of a field of urbandict's layers (a fixed table; a name
// not in it is cut to 10 characters, and made unique with a digit). `taken` holds the names
// the layer already uses.
std::string shapefile_field_name(const std::string& name, const std::vector<std::string>& taken);

// The layers an `export_layers` value names, in the result's order: "dictionary", or "all"
// (every layer of the result that schemas/v1/layers.json declares).
std::vector<std::string> layers_to_export(const std::string& result_path, const std::string& which);

// True when the format holds one layer per file, so that several layers make a directory.
bool one_layer_per_file(vector_format format);
// The extension a file of that format has (".shp").
const char* extension_of(vector_format format);

// The names of the files export_vector_layers() may write for `layers` (a directory's, or
// those beside a file `target`): each layer's file with the sidecars its driver makes (a
// Shapefile's .shx/.dbf/.prj/.cpg, a CSV's .csvt/.prj) and its .qml style.
std::vector<std::string> files_written(vector_format format, const std::vector<std::string>& layers, bool into_directory,
                                       const std::string& target);

// Copies `layers` of the result into `out` (its target: one file; or, for one_layer_per_file
// formats with several layers, a directory of <layer><extension>). Returns the report's
// output.layers entries and fills `renamed` with the Shapefile field names changed per layer.
nlohmann::json export_vector_layers(const std::string& result_path, const std::vector<std::string>& layers, vector_format format,
                                    bool into_directory, staged_output& out, nlohmann::json& renamed, const progress& progress);

}  // namespace urbandict::exporting
