#include "io/layer_writer.hpp"

#include <sqlite3.h>

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <memory>

#include <cpl_conv.h>
#include <gdal_priv.h>
#include <nlohmann/json.hpp>
#include <ogrsf_frmts.h>

#include "core/error.hpp"
#include "io/file_output.hpp"
#include "io/gdal_errors.hpp"
#include "io/layer_styles.hpp"
#include "io/qgis_project.hpp"
#include "request/schemas.hpp"

namespace urbandict::io {
namespace fs = std::filesystem;
namespace {

const nlohmann::json& layer_schema(const std::string& name) {
  static const nlohmann::json layers = nlohmann::json::parse(request::embedded_schema("layers.json"))["layers"];
  if (!layers.contains(name)) throw error(status::internal, "layer '" + name + "' is not declared in schemas/v1/layers.json");
  return layers[name];
}

// The field names of each layer, in layers.json's order, read once.
const std::vector<std::string>& field_names(const std::string& layer) {
  static const std::map<std::string, std::vector<std::string>> names = [] {
    std::map<std::string, std::vector<std::string>> all;
    const nlohmann::json layers = nlohmann::json::parse(request::embedded_schema("layers.json"))["layers"];
    for (const auto& [name, schema] : layers.items())
      for (const auto& f : schema["fields"]) all[name].push_back(f["name"].get<std::string>());
    return all;
  }();
  const auto it = names.find(layer);
  if (it == names.end()) throw error(status::internal, "layer '" + layer + "' is not declared in schemas/v1/layers.json");
  return it->second;
}

OGRwkbGeometryType geometry_type(const std::string& name) {
  if (name == "MultiPolygon") return wkbMultiPolygon;
  if (name == "Polygon") return wkbPolygon;
  if (name == "Point") return wkbPoint;
  if (name == "None") return wkbNone;
  return wkbUnknown;
}

OGRFieldType field_type(const std::string& name) {
  if (name == "Integer") return OFTInteger;
  if (name == "Integer64") return OFTInteger64;
  if (name == "Real") return OFTReal;
  return OFTString;
}

struct format_choice {
  const char* driver;
  std::vector<std::string> creation_options;
};

format_choice format_for(const fs::path& target) {
  std::string ext = target.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".gpkg") return {"GPKG", {}};
  // INIT_WITH_EPSG=NO: only the CRS used goes into spatial_ref_sys (6.7 MB less per file).
  if (ext == ".sqlite") return {"SQLite", {"SPATIALITE=YES", "INIT_WITH_EPSG=NO"}};
  throw error(status::output, "output '" + target.string() + "': the extension '" + ext +
                                  "' does not name a format that holds several layers; use .gpkg (GeoPackage) or .sqlite (SpatiaLite), "
                                  "then ogr2ogr a layer to the format you need");
}

// What a rollback after a failed statement said, as a second error ("" if nothing). SQLite
// rolls a transaction back itself on a full disk: that the rollback then finds none says
// nothing more, and is left out.
std::string rollback_says(const gdal_error_capture& errors) {
  const std::string& e = errors.last_error();
  if (e.empty() || e.find("no transaction is active") != std::string::npos) return std::string();
  return "; rolling back then failed too: " + e;
}

}  // namespace

row_builder::row_builder(const std::string& layer)
    : m_layer(layer), m_names(&field_names(layer)), m_values(m_names->size()), m_set(m_names->size(), 0) {}

row_builder& row_builder::set(std::string_view field, field_value value) {
  const std::size_t count = m_names->size();
  std::size_t i = m_next;
  for (std::size_t tried = 0; tried < count && (*m_names)[i] != field; ++tried) i = i + 1 == count ? 0 : i + 1;
  if (count == 0 || (*m_names)[i] != field)
    throw error(status::internal, "layer '" + m_layer + "' has no field '" + std::string(field) + "' in schemas/v1/layers.json");
  if (m_set[i]) throw error(status::internal, "layer '" + m_layer + "': field '" + std::string(field) + "' set twice in one row");
  m_values[i] = std::move(value);
  m_set[i] = 1;
  m_next = i + 1 == count ? 0 : i + 1;
  return *this;
}

output_row row_builder::take(std::vector<unsigned char> wkb) {
  for (std::size_t i = 0; i < m_set.size(); ++i)
    if (!m_set[i]) throw error(status::internal, "layer '" + m_layer + "': field '" + (*m_names)[i] + "' left unset in a row");
  output_row row{std::move(m_values), std::move(wkb)};
  m_values.assign(m_names->size(), field_value{});
  std::fill(m_set.begin(), m_set.end(), 0);
  m_next = 0;
  return row;
}

void check_output_target(const std::string& target, bool overwrite, const input_files& inputs) {
  format_for(fs::path(target));
  check_file_target(target, overwrite, inputs);
}

output_dataset::output_dataset(const std::string& target, bool overwrite, const input_files& inputs, const std::string& crs_wkt)
    : m_target(target), m_crs_wkt(crs_wkt), m_overwrite(overwrite), m_inputs(inputs) {
  check_output_target(target, overwrite, inputs);
  const fs::path path(target);
  const format_choice format = format_for(path);
  m_driver = format.driver;
  std::error_code ec;
  remove_abandoned_partials(target);
  m_temporary = partial_path(target, path.extension().string());
  fs::remove(m_temporary, ec);
  // GeoPackage records "now" in gpkg_contents; a fixed date keeps the same run's output the
  // same bytes (GDAL reads OGR_CURRENT_DATE for it). Thread-local, so other threads keep theirs.
  gdal_error_capture gdal_errors;
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName(format.driver);
  if (driver == nullptr) throw error(status::output, std::string("GDAL has no ") + format.driver + " driver");
  CPLStringList options;
  for (const auto& o : format.creation_options) options.AddString(o.c_str());
  if (const char* previous = CPLGetThreadLocalConfigOption("OGR_CURRENT_DATE", nullptr)) m_previous_current_date = previous;
  CPLSetThreadLocalConfigOption("OGR_CURRENT_DATE", "2000-01-01T00:00:00.000Z");
  m_ds = driver->Create(m_temporary.c_str(), 0, 0, 0, GDT_Unknown, options.List());
  // GDAL hands back a dataset even when writing its first tables failed (a full disk): that
  // error, not a later "no such table", is the one to report.
  if (m_ds == nullptr || !gdal_errors.last_error().empty()) {
    CPLSetThreadLocalConfigOption("OGR_CURRENT_DATE", m_previous_current_date.empty() ? nullptr : m_previous_current_date.c_str());
    discard();
    throw error(status::output, "cannot create output '" + target + "'" + gdal_says(gdal_errors));
  }
}

output_dataset::~output_dataset() {
  if (!m_committed) discard();
  CPLSetThreadLocalConfigOption("OGR_CURRENT_DATE", m_previous_current_date.empty() ? nullptr : m_previous_current_date.c_str());
}

void output_dataset::discard() noexcept {
  if (m_ds != nullptr) {
    GDALClose(m_ds);
    m_ds = nullptr;
  }
  std::error_code ec;
  for (const char* suffix : {"", "-journal", "-wal", "-shm"}) fs::remove(m_temporary + suffix, ec);
}

std::int64_t output_dataset::write_layer(const std::string& name, const std::vector<output_row>& rows) { return write_rows(name, rows, false); }

std::int64_t output_dataset::append_layer(const std::string& name, const std::vector<output_row>& rows) { return write_rows(name, rows, true); }

std::int64_t output_dataset::write_rows(const std::string& name, const std::vector<output_row>& rows, bool append) {
  gdal_error_capture gdal_errors;
  const nlohmann::json& schema = layer_schema(name);
  const OGRwkbGeometryType type = geometry_type(schema["geometry"]);
  OGRSpatialReference srs;
  srs.importFromWkt(m_crs_wkt.c_str());
  srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  const auto& fields = schema["fields"];
  const bool created = std::find(m_layers.begin(), m_layers.end(), name) != m_layers.end();
  OGRLayer* layer = append && created ? m_ds->GetLayerByName(name.c_str()) : nullptr;
  if (layer == nullptr) {
    CPLStringList options;
    if (m_driver == "GPKG") options.AddString(("DESCRIPTION=" + schema["description"].get<std::string>()).c_str());
    layer = m_ds->CreateLayer(name.c_str(), type == wkbNone ? nullptr : &srs, type, options.List());
    if (layer == nullptr) throw error(status::output, "cannot create layer '" + name + "' in '" + m_target + "'" + gdal_says(gdal_errors));
    for (const auto& f : fields) {
      OGRFieldDefn defn(f["name"].get<std::string>().c_str(), field_type(f["type"]));
      if (layer->CreateField(&defn) != OGRERR_NONE)
        throw error(status::output, "cannot create field '" + f["name"].get<std::string>() + "' of layer '" + name + "'" + gdal_says(gdal_errors));
    }
  }
  if (m_ds->StartTransaction() != OGRERR_NONE) throw error(status::output, "cannot write '" + m_target + "'" + gdal_says(gdal_errors));
  std::int64_t written = 0;
  for (const auto& row : rows) {
    // A row that disagrees with layers.json is a bug of its builder: said, never written short.
    if (row.fields.size() != fields.size())
      throw error(status::internal, "layer '" + name + "', row " + std::to_string(written + 1) + ": " + std::to_string(row.fields.size()) +
                                        " values for the " + std::to_string(fields.size()) + " fields layers.json declares");
    OGRFeature feature(layer->GetLayerDefn());
    for (std::size_t i = 0; i < row.fields.size(); ++i) {
      const int index = static_cast<int>(i);
      std::visit([&](const auto& v) {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, std::monostate>) feature.SetFieldNull(index);
        else if constexpr (std::is_same_v<T, std::int64_t>) feature.SetField(index, static_cast<GIntBig>(v));
        else if constexpr (std::is_same_v<T, double>) feature.SetField(index, v);
        else feature.SetField(index, v.c_str());
      }, row.fields[i]);
    }
    if (!row.wkb.empty() && type != wkbNone) {
      OGRGeometry* g = nullptr;
      if (OGRGeometryFactory::createFromWkb(row.wkb.data(), &srs, &g, row.wkb.size()) != OGRERR_NONE || g == nullptr)
        throw error(status::internal, "layer '" + name + "', row " + std::to_string(written + 1) + ": its geometry (" +
                                          std::to_string(row.wkb.size()) + " bytes of WKB) does not parse");
      if (type == wkbMultiPolygon) g = OGRGeometryFactory::forceToMultiPolygon(g);
      feature.SetGeometryDirectly(g);
    }
    if (layer->CreateFeature(&feature) != OGRERR_NONE) {
      // The insert's own error (SQLite's "database or disk is full") is the one to report; a
      // rollback SQLite already made itself then fails too, and comes second.
      const std::string why = gdal_says(gdal_errors);
      gdal_errors.clear();
      m_ds->RollbackTransaction();
      throw error(status::output, "cannot write feature " + std::to_string(written + 1) + " of layer '" + name + "' to '" + m_target + "'" + why +
                                      rollback_says(gdal_errors));
    }
    ++written;
  }
  if (m_ds->CommitTransaction() != OGRERR_NONE)
    throw error(status::output, "cannot write layer '" + name + "' to '" + m_target + "'" + gdal_says(gdal_errors));
  if (!created) m_layers.push_back(name);
  return written;
}

void output_dataset::add_relation(relation r) { m_relations.push_back(std::move(r)); }

namespace {

// The GeoPackage Related Tables Extension (OGC 18-000): one gpkgext_relations row and one
// mapping table per relation, both registered in gpkg_extensions; the mapping tables are
// attribute tables of gpkg_contents. Everything in one transaction.
void write_relations(const std::string& path, const std::string& target, const std::vector<output_dataset::relation>& relations) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
    const std::string why = db != nullptr ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    throw error(status::output, "cannot add the related tables to '" + target + "': " + why);
  }
  auto fail = [&](const std::string& what) {
    const std::string why = sqlite3_errmsg(db);
    sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
    sqlite3_close(db);
    throw error(status::output, "cannot add the related tables to '" + target + "' (" + what + "): " + why);
  };
  auto exec = [&](const std::string& sql) {
    if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr) != SQLITE_OK) fail(sql.substr(0, 60));
  };
  const std::string definition = "'http://www.geopackage.org/18-000.html'";
  exec("BEGIN");
  exec("CREATE TABLE gpkgext_relations (id INTEGER PRIMARY KEY AUTOINCREMENT, base_table_name TEXT NOT NULL, "
       "base_primary_column TEXT NOT NULL DEFAULT 'id', related_table_name TEXT NOT NULL, related_primary_column TEXT NOT NULL DEFAULT 'id', "
       "relation_name TEXT NOT NULL, mapping_table_name TEXT NOT NULL UNIQUE)");
  exec("INSERT INTO gpkg_extensions (table_name, column_name, extension_name, definition, scope) VALUES "
       "('gpkgext_relations', NULL, 'related_tables', " + definition + ", 'read-write')");
  for (const auto& r : relations) {
    // Names come from the layer schema, never from user input; quoted all the same.
    const std::string mapping = "\"" + r.mapping_table + "\"";
    exec("CREATE TABLE " + mapping + " (base_id INTEGER NOT NULL, related_id INTEGER NOT NULL)");
    exec("INSERT INTO gpkg_extensions (table_name, column_name, extension_name, definition, scope) VALUES ('" + r.mapping_table +
         "', NULL, 'related_tables', " + definition + ", 'read-write')");
    exec("INSERT INTO gpkg_contents (table_name, data_type, identifier, description, last_change) VALUES ('" + r.mapping_table +
         "', 'attributes', '" + r.mapping_table + "', 'related tables mapping: " + r.base_table + " -> " + r.related_table +
         "', '2000-01-01T00:00:00.000Z')");
    exec("INSERT INTO gpkgext_relations (base_table_name, base_primary_column, related_table_name, related_primary_column, relation_name, "
         "mapping_table_name) VALUES ('" + r.base_table + "', 'fid', '" + r.related_table + "', 'fid', 'features', '" + r.mapping_table + "')");
    sqlite3_stmt* insert = nullptr;
    if (sqlite3_prepare_v2(db, ("INSERT INTO " + mapping + " (base_id, related_id) VALUES (?, ?)").c_str(), -1, &insert, nullptr) != SQLITE_OK)
      fail("prepare " + r.mapping_table);
    for (const auto& [base, related] : r.pairs) {
      sqlite3_bind_int64(insert, 1, base);
      sqlite3_bind_int64(insert, 2, related);
      if (sqlite3_step(insert) != SQLITE_DONE) {
        sqlite3_finalize(insert);
        fail("insert into " + r.mapping_table);
      }
      sqlite3_reset(insert);
    }
    sqlite3_finalize(insert);
  }
  exec("COMMIT");
  if (sqlite3_close(db) != SQLITE_OK) throw error(status::output, "cannot close '" + target + "' after adding the related tables");
}

// QGIS's layer_styles table, as QGIS 3.22 creates it (same columns, types and widths), one
// default row per styled layer. Keyed by table and geometry column, as QGIS looks a layer's
// default up; update_time is fixed, like gpkg_contents' dates, so the bytes stay the same.
// The facts of the result that layer `name`'s style asks for (styles.json's categories or
// graduated), read back from the layers written: the categorised field's values by count, the
// most used first (ties by value, so a result always gets the same classes), or the graduated
// field's range. A layer not written counts as empty.
style_facts facts_for(GDALDataset& ds, const std::string& name) {
  style_facts facts;
  const facts_wanted wanted = wanted_facts(name);
  if (wanted.field.empty()) return facts;
  OGRLayer* layer = ds.GetLayerByName(wanted.counted_in.c_str());
  if (layer == nullptr) return facts;
  const int field = layer->GetLayerDefn()->GetFieldIndex(wanted.field.c_str());
  if (field < 0) throw error(status::internal, "style of layer '" + name + "': layer '" + wanted.counted_in + "' has no field '" + wanted.field + "'");
  std::map<std::int64_t, std::int64_t> counts;
  layer->ResetReading();
  for (auto& feature : *layer)
    if (feature->IsFieldSetAndNotNull(field)) ++counts[feature->GetFieldAsInteger64(field)];
  if (counts.empty()) return facts;
  if (wanted.range) {
    facts.range = std::pair{counts.begin()->first, counts.rbegin()->first};
    return facts;
  }
  facts.counts.assign(counts.begin(), counts.end());
  std::stable_sort(facts.counts.begin(), facts.counts.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  return facts;
}

// Returns the styles written, by layer.
std::vector<std::pair<std::string, layer_style>> write_styles(GDALDataset& ds, const std::vector<std::string>& layers, const std::string& target) {
  std::vector<std::pair<std::string, layer_style>> styled;
  for (const auto& name : layers)
    if (auto style = default_style(name, facts_for(ds, name))) styled.emplace_back(name, std::move(*style));
  if (styled.empty()) return styled;
  gdal_error_capture gdal_errors;
  CPLStringList options;
  options.AddString("FID=id");
  if (std::string(ds.GetDriverName()) == "GPKG") options.AddString("DESCRIPTION=QGIS layer styles: urbandict's default style of each output layer");
  OGRLayer* table = ds.CreateLayer("layer_styles", nullptr, wkbNone, options.List());
  if (table == nullptr) throw error(status::output, "cannot create the layer_styles table in '" + target + "'" + gdal_says(gdal_errors));
  struct column {
    const char* name;
    OGRFieldType type;
    int width;
  };
  const column columns[] = {{"f_table_catalog", OFTString, 256}, {"f_table_schema", OFTString, 256}, {"f_table_name", OFTString, 256},
                            {"f_geometry_column", OFTString, 256}, {"styleName", OFTString, 30}, {"styleQML", OFTString, 0},
                            {"styleSLD", OFTString, 0}, {"useAsDefault", OFTInteger, 0}, {"description", OFTString, 0},
                            {"owner", OFTString, 30}, {"ui", OFTString, 30}, {"update_time", OFTDateTime, 0}};
  for (const auto& c : columns) {
    OGRFieldDefn defn(c.name, c.type);
    defn.SetWidth(c.width);
    if (c.type == OFTInteger) defn.SetSubType(OFSTBoolean);
    if (c.type == OFTDateTime) defn.SetDefault("CURRENT_TIMESTAMP");
    if (table->CreateField(&defn) != OGRERR_NONE)
      throw error(status::output, std::string("cannot create field '") + c.name + "' of layer_styles in '" + target + "'" + gdal_says(gdal_errors));
  }
  if (ds.StartTransaction() != OGRERR_NONE) throw error(status::output, "cannot write '" + target + "'" + gdal_says(gdal_errors));
  for (const auto& [name, style] : styled) {
    OGRLayer* layer = ds.GetLayerByName(name.c_str());
    OGRFeature row(table->GetLayerDefn());
    row.SetField("f_table_catalog", "");
    row.SetField("f_table_schema", "");
    row.SetField("f_table_name", name.c_str());
    row.SetField("f_geometry_column", layer != nullptr ? layer->GetGeometryColumn() : "");
    row.SetField("styleName", name.c_str());
    row.SetField("styleQML", style.qml.c_str());
    row.SetField("styleSLD", style.sld.c_str());
    row.SetField("useAsDefault", 1);
    row.SetField("description", ("urbandict default style of " + name).c_str());
    row.SetField("owner", "");
    row.SetField("update_time", 2000, 1, 1, 0, 0, 0.0f, 100);
    if (table->CreateFeature(&row) != OGRERR_NONE) {
      const std::string why = gdal_says(gdal_errors);
      gdal_errors.clear();
      ds.RollbackTransaction();
      throw error(status::output, "cannot write the style of layer '" + name + "' to '" + target + "'" + why + rollback_says(gdal_errors));
    }
  }
  if (ds.CommitTransaction() != OGRERR_NONE) throw error(status::output, "cannot write the layer styles to '" + target + "'" + gdal_says(gdal_errors));
  return styled;
}

}  // namespace

void output_dataset::finish(publication& out) {
  const auto styled = write_styles(*m_ds, m_layers, m_target);
  gdal_error_capture gdal_errors;
  GDALClose(m_ds);
  m_ds = nullptr;
  if (!gdal_errors.last_error().empty()) throw error(status::output, "cannot finish writing '" + m_target + "'" + gdal_says(gdal_errors));
  if (m_driver == "GPKG" && !m_relations.empty()) write_relations(m_temporary, m_target, m_relations);
  if (m_driver == "GPKG") {
    // The map as a QGIS project in the file, named after it (qgis_project.hpp).
    std::map<std::string, std::string> qml_by_layer;
    for (const auto& [name, style] : styled) qml_by_layer[name] = style.qml;
    store_map_project(m_temporary, m_target, m_crs_wkt, m_layers, qml_by_layer);
  }
  sync_file(m_temporary, m_target);
  // The publication removes the temporary from here on, unless it publishes it.
  out.add(m_temporary, m_target);
  m_committed = true;
}

void output_dataset::commit() {
  publication out(m_inputs, m_overwrite);
  finish(out);
  out.publish();
}

}  // namespace urbandict::io
