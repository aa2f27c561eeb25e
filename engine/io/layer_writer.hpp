#pragma once
// Writing output layers through OGR. The output appears complete or not at all: everything is
// written to a temporary file beside the target, which is renamed over it only by commit().
// Layers and fields are created from schemas/v1/layers.json, the one place that declares them.
#include <cstdint>
#include <string>
#include <utility>
#include <variant>
#include <vector>

class GDALDataset;

namespace urbandict::io {

using field_value = std::variant<std::monostate, std::int64_t, double, std::string>;

struct output_row {
  std::vector<field_value> fields;       // in the order of the layer's fields in layers.json
  std::vector<unsigned char> wkb;        // empty: no geometry
};

// The checks output_dataset makes before it writes anything (format, directory, an existing
// file, an input), to be run before a long computation so a bad target fails at once.
// Throws urbandict::error(status::output).
void check_output_target(const std::string& target, bool overwrite, const std::vector<std::string>& input_files);

// Flushes a file to disk, so a rename publishes bytes that are really there.
void sync_file(const std::string& path);

class output_dataset {
public:
  // Picks the OGR driver by the target's extension, refuses an existing target unless
  // `overwrite`, and any target that is one of `input_files`. Throws urbandict::error(status::output).
  output_dataset(const std::string& target, bool overwrite, const std::vector<std::string>& input_files,
                 const std::string& crs_wkt);
  ~output_dataset();  // removes the temporary file unless committed
  output_dataset(const output_dataset&) = delete;
  output_dataset& operator=(const output_dataset&) = delete;

  // Creates layer `name` of layers.json and writes rows in one transaction; returns the count.
  std::int64_t write_layer(const std::string& name, const std::vector<output_row>& rows);
  // A GeoPackage related-tables relation (a mapping table of base fid -> related fid), written
  // by commit() with SQLite directly (GDAL 3.6 cannot write them). Ignored by other formats.
  struct relation {
    std::string base_table, related_table, mapping_table;
    std::vector<std::pair<std::int64_t, std::int64_t>> pairs;
  };
  void add_relation(relation r);

  // Writes the default style of each layer written that schemas/v1/styles names (the
  // layer_styles table QGIS reads), closes the dataset, writes the relations, and renames it
  // over the target.
  void commit();

  const std::string& driver() const noexcept { return m_driver; }
  const std::string& target() const noexcept { return m_target; }

private:
  void discard() noexcept;
  std::string m_target;
  std::string m_temporary;
  std::string m_driver;
  std::string m_crs_wkt;
  GDALDataset* m_ds = nullptr;
  bool m_committed = false;
  std::string m_previous_current_date;
  std::vector<relation> m_relations;
  std::vector<std::string> m_layers;  // written, in order
};

}  // namespace urbandict::io
