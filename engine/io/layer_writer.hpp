#pragma once
// Writing output layers through OGR. The output appears complete or not at all: everything is
// written to a temporary file beside the target, which is published (file_output.hpp) only by
// commit(), or handed by finish() to a publication that publishes it with a run's other files.
// Layers and fields are created from schemas/v1/layers.json, the one place that declares them.
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "io/file_output.hpp"

class GDALDataset;

namespace urbandict::io {


using field_value = std::variant<std::monostate, std::int64_t, double, std::string>;

struct output_row {
  std::vector<field_value> fields;       // one per field of the layer in layers.json, in its order
  std::vector<unsigned char> wkb;        // empty: no geometry
};

// The rows of one layer of layers.json, filled by field name, so a builder cannot put a value
// in the wrong column or leave one out when the schema changes. Every declared field is set
// once per row (std::monostate{} for NULL) before take(). A layer or field name layers.json
// does not declare, a field set twice or one left unset is a bug of the builder:
// urbandict::error(status::internal) naming the layer and the field.
class row_builder {
public:
  explicit row_builder(const std::string& layer);
  row_builder& set(std::string_view field, field_value value);
  // The row, with its geometry (empty: none); the builder is then ready for the next row.
  output_row take(std::vector<unsigned char> wkb = {});

private:
  std::string m_layer;
  const std::vector<std::string>* m_names;
  std::vector<field_value> m_values;
  std::vector<char> m_set;
  std::size_t m_next = 0;  // where a name is looked for first: builders mostly set fields in order
};

// The checks output_dataset makes before it writes anything (format, directory, an existing
// file, an input), to be run before a long computation so a bad target fails at once.
// Throws urbandict::error(status::output).
void check_output_target(const std::string& target, bool overwrite, const input_files& inputs);

class output_dataset {
public:
  // Picks the OGR driver by the target's extension, refuses an existing target unless
  // `overwrite`, and any target that is one of the `inputs`. Throws urbandict::error(status::output).
  output_dataset(const std::string& target, bool overwrite, const input_files& inputs, const std::string& crs_wkt);
  ~output_dataset();  // removes the temporary file unless committed or handed over
  output_dataset(const output_dataset&) = delete;
  output_dataset& operator=(const output_dataset&) = delete;

  // Creates layer `name` of layers.json and writes rows in one transaction; returns the count.
  // A row without exactly one value per declared field, or with a WKB that does not parse, is
  // a bug of its builder: urbandict::error(status::internal), nothing written short.
  std::int64_t write_layer(const std::string& name, const std::vector<output_row>& rows);
  // The same, but the first call creates the layer and each later one adds its rows after
  // those written before (a partitioned build writes each partition's as it is made).
  std::int64_t append_layer(const std::string& name, const std::vector<output_row>& rows);
  // A GeoPackage related-tables relation (a mapping table of base fid -> related fid), written
  // by commit() with SQLite directly (GDAL 3.6 cannot write them). Ignored by other formats.
  struct relation {
    std::string base_table, related_table, mapping_table;
    std::vector<std::pair<std::int64_t, std::int64_t>> pairs;
  };
  void add_relation(relation r);

  // Writes the default style of each layer written that schemas/v1/styles names (the
  // layer_styles table QGIS reads), closes the dataset, writes the relations, flushes it to
  // disk and hands the complete temporary file to `out`, to be published at the target.
  void finish(publication& out);
  // finish() into a publication of this file alone, published at once.
  void commit();

  const std::string& driver() const noexcept { return m_driver; }
  const std::string& target() const noexcept { return m_target; }

private:
  std::int64_t write_rows(const std::string& name, const std::vector<output_row>& rows, bool append);
  void discard() noexcept;
  std::string m_target;
  std::string m_temporary;
  std::string m_driver;
  std::string m_crs_wkt;
  GDALDataset* m_ds = nullptr;
  bool m_overwrite = false;
  input_files m_inputs;
  bool m_committed = false;  // or handed over by finish()
  std::string m_previous_current_date;
  std::vector<relation> m_relations;
  std::vector<std::string> m_layers;  // written, in order
};

// Rows appended to one layer of `out` in blocks, so that a table of millions of rows (a city's
// class tree and steps) is never held whole: every `block` rows added go to append_layer, and
// finish() writes the rest (creating the layer when no row came) and returns the rows written.
class layer_appender {
public:
  layer_appender(output_dataset& out, std::string layer, std::size_t block = 65536) : m_out(out), m_layer(std::move(layer)), m_block(block) {}
  void add(output_row row) {
    m_rows.push_back(std::move(row));
    if (m_rows.size() >= m_block) flush();
  }
  std::int64_t finish() {
    if (!m_rows.empty() || m_written == 0) flush();
    return m_written;
  }

private:
  void flush() {
    m_written += m_out.append_layer(m_layer, m_rows);
    m_rows.clear();
  }
  output_dataset& m_out;
  std::string m_layer;
  std::size_t m_block;
  std::vector<output_row> m_rows;
  std::int64_t m_written = 0;
};

}  // namespace urbandict::io
