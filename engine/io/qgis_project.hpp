#pragma once
// A QGIS project stored in the output GeoPackage itself (its qgis_projects table, the table
// QGIS's GeoPackage project storage reads: name, metadata, content = the hex text of the .qgz
// bytes), so a planner who receives only the .gpkg opens "the project in it" and sees the map:
// one group named after the file, the layers in the map's order with their default styles,
// acquisition_sites off, and the relations instances -> dictionary -> clusters.
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace urbandict::io {

struct project_layer {
  std::string name;
  std::string qml;  // the layer's default style (layer_styles.hpp), embedded in the project
};

// A field of one output layer that holds the id of a feature of another, by the same name
// (the `references` of a field in schemas/v1/layers.json): a word's instances, a cluster's words.
struct layer_relation {
  std::string referencing;  // the layer holding the field
  std::string field;        // in both layers
  std::string referenced;   // the layer whose features it names
};

// The relations between layers that are all among `present`, by the referencing layer's name.
std::vector<layer_relation> layer_relations(const std::vector<std::string>& present);

// The layers of `written` that go on the map, top first: in the order of the algorithm of
// schemas/v1/algorithms.json whose `outputs` hold most of them, and only those with a style
// (the layers with geometry; attribute tables stay out of the map).
std::vector<std::string> map_order(const std::vector<std::string>& written);

// The project document (.qgs XML) of a GeoPackage named `file_name`: each layer's source is
// "./<file_name>|layername=<layer>", relative to the GeoPackage, as QGIS itself writes them.
std::string qgis_project_xml(const std::string& project_name, const std::string& file_name, const std::string& crs_wkt,
                             const std::vector<project_layer>& top_first);

// A .qgz: a zip holding `qgs` as <project_name>.qgs, stored (not deflated) with a fixed date, so
// a result's bytes are the same run to run.
std::string qgz_bytes(const std::string& project_name, const std::string& qgs);

// Stores the project `project_name` (replacing one of that name) in the GeoPackage at `path`
// with SQLite. `target` names the output in messages. Throws urbandict::error(status::output).
void store_qgis_project(const std::string& path, const std::string& target, const std::string& project_name, const std::string& qgz);

// The map of a GeoPackage written at `path`, to be published at `target`: the project named
// after the target's file, of the `written` layers that have a style in `qml_by_layer`, in
// map_order(written), sources relative to the file. Nothing when no layer has a style. The one
// step the build's result and a GeoPackage export share. Throws urbandict::error(status::output).
void store_map_project(const std::string& path, const std::string& target, const std::string& crs_wkt,
                       const std::vector<std::string>& written, const std::map<std::string, std::string>& qml_by_layer);

}  // namespace urbandict::io
