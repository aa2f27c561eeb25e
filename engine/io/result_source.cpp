#include "io/result_source.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <map>
#include <memory>
#include <vector>

#include <cpl_vsi.h>
#include <gdal_priv.h>
#include <ogrsf_frmts.h>

#include "core/error.hpp"
#include "core/utf8.hpp"
#include "io/file_output.hpp"
#include "io/gdal_errors.hpp"

namespace urbandict::io {
namespace {

struct dataset_closer {
  void operator()(GDALDataset* ds) const noexcept { GDALClose(ds); }
};

// One layer of the result, its fields looked up by name once: a file missing one is not a
// urbandict result, and the message says which file, layer and field.
class layer_reader {
public:
  layer_reader(GDALDataset& ds, const std::string& path, const std::string& name) : m_name(name) {
    m_what = "layer '" + name + "' of '" + path + "'";
    m_layer = ds.GetLayerByName(name.c_str());
    if (m_layer == nullptr)
      throw error(status::input_invalid, "'" + path + "' is not a urbandict result: it has no layer '" + name + "' (write one with urbandict build)");
    check_numeric_fields(ds, path, name);
  }

  int field(const char* name) const {
    const int index = m_layer->GetLayerDefn()->GetFieldIndex(name);
    if (index < 0) throw error(status::input_invalid, m_what + " has no field '" + name + "': not a urbandict result, or written by another version");
    return index;
  }

  // Every feature in FID order, handed to `read`.
  template <typename Fn>
  void each(const gdal_error_capture& gdal_errors, Fn&& read) {
    m_layer->ResetReading();
    std::int64_t count = 0;
    for (std::unique_ptr<OGRFeature> f(m_layer->GetNextFeature()); f; f.reset(m_layer->GetNextFeature())) {
      read(*f);
      ++count;
    }
    if (!gdal_errors.last_error().empty())
      throw error(status::input_invalid, m_what + " cannot be read completely (after " + std::to_string(count) + " features)" + gdal_says(gdal_errors));
  }

  OGRLayer& layer() { return *m_layer; }
  const std::string& what() const { return m_what; }

private:
  std::string m_name, m_what;
  OGRLayer* m_layer = nullptr;
};

std::optional<double> optional_real(const OGRFeature& f, int index) {
  if (!f.IsFieldSetAndNotNull(index)) return std::nullopt;
  return f.GetFieldAsDouble(index);
}

wkb_bytes geometry_of(const OGRFeature& f) {
  const OGRGeometry* g = f.GetGeometryRef();
  if (g == nullptr) return {};
  wkb_bytes out(g->WkbSize());
  g->exportToWkb(wkbNDR, out.data(), wkbVariantIso);
  return out;
}

std::string crs_wkt_of(OGRLayer& layer) {
  const OGRSpatialReference* srs = layer.GetSpatialRef();
  if (srs == nullptr) return {};
  char* wkt = nullptr;
  const char* options[] = {"FORMAT=WKT2_2019", nullptr};
  srs->exportToWkt(&wkt, options);
  std::string out = wkt != nullptr ? wkt : "";
  CPLFree(wkt);
  return out;
}

}  // namespace

// SQLite keeps any value in any column, and OGR reads a text in a numeric column as 0: a
// result changed after urbandict wrote it would be read as numbers it never held. So every
// numeric field of the layer is checked to hold numbers (or null) only, and the first value
// that does not is named by table, row and field. Results are GeoPackages, so the SQL is
// SQLite's own.
void check_numeric_fields(GDALDataset& ds, const std::string& path, const std::string& table) {
  OGRLayer* layer = ds.GetLayerByName(table.c_str());
  if (layer == nullptr) return;
  // An SQL identifier, its quotes doubled: a changed file may name a table or field anyhow.
  const auto quoted = [](const std::string& name) {
    std::string out = "\"";
    for (const char c : name) out += c == '"' ? std::string("\"\"") : std::string(1, c);
    return out + "\"";
  };
  OGRFeatureDefn* defn = layer->GetLayerDefn();
  std::string columns, condition;
  std::vector<std::string> names;
  for (int i = 0; i < defn->GetFieldCount(); ++i) {
    const OGRFieldType type = defn->GetFieldDefn(i)->GetType();
    if (type != OFTInteger && type != OFTInteger64 && type != OFTReal) continue;
    const std::string name = defn->GetFieldDefn(i)->GetNameRef();
    const std::string column = quoted(name);
    const std::string allowed = type == OFTReal ? "('real', 'integer', 'null')" : "('integer', 'null')";
    const std::string k = std::to_string(names.size());
    columns += ", (typeof(" + column + ") NOT IN " + allowed + ") AS bad_" + k + ", quote(" + column + ") AS text_" + k;
    condition += std::string(condition.empty() ? "" : " OR ") + "typeof(" + column + ") NOT IN " + allowed;
    names.push_back(name);
  }
  if (names.empty()) return;
  const char* fid = layer->GetFIDColumn();
  const std::string fid_column = fid != nullptr && *fid != '\0' ? std::string(fid) : "rowid";
  // Every column aliased, so OGR takes none of them as the FID of its result set.
  const std::string sql = "SELECT CAST(" + quoted(fid_column) + " AS TEXT) AS row_id" + columns + " FROM " + quoted(table) + " WHERE " + condition + " LIMIT 1";
  OGRLayer* found = ds.ExecuteSQL(sql.c_str(), nullptr, "NATIVE");
  if (found == nullptr) return;  // not SQLite underneath: the readers' own checks apply
  std::unique_ptr<OGRFeature> row(found->GetNextFeature());
  std::string message;
  if (row) {
    for (std::size_t k = 0; k < names.size() && message.empty(); ++k)
      if (row->GetFieldAsInteger(("bad_" + std::to_string(k)).c_str()) != 0)
        message = "result '" + path + "', table '" + table + "', row " + row->GetFieldAsString("row_id") + ", field '" + names[k] + "': " +
                  as_utf8(row->GetFieldAsString(("text_" + std::to_string(k)).c_str())) + " is not a number (the file was changed after urbandict wrote it)";
  }
  ds.ReleaseResultSet(found);
  if (!message.empty()) throw error(status::input_invalid, message);
}


std::optional<std::int64_t> run_count(const std::string& text) {
  if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos) return std::nullopt;
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (errno != 0 || *end != '\0') return std::nullopt;
  return v;
}

std::optional<double> run_eps(const std::string& text) {
  if (text.empty() || text.find_first_not_of("0123456789.eE+-") != std::string::npos) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (*end != '\0' || !std::isfinite(v) || v <= 0) return std::nullopt;
  return v;
}

namespace {

void read_run(GDALDataset& ds, const std::string& path, result_dataset& out, const gdal_error_capture& gdal_errors) {
  layer_reader run(ds, path, "run");
  const int key = run.field("key"), value = run.field("value");
  std::map<std::string, GIntBig> row_of;
  run.each(gdal_errors, [&](const OGRFeature& f) {
    out.run[f.GetFieldAsString(key)] = f.GetFieldAsString(value);
    row_of[f.GetFieldAsString(key)] = f.GetFID();
  });
  // The rows read back as numbers (the counts, the eps a cut or synthesize starts from) are
  // checked here, once, so no reader meets a value it cannot convert.
  for (const auto& [name, text] : out.run) {
    const bool count = name.rfind("count.", 0) == 0;
    if (!count && name != "metric.eps") continue;
    const std::string where = "result '" + path + "', table 'run', row " + std::to_string(row_of[name]) + " ('" + name + "'), field 'value': '" + text + "'";
    if (count ? !run_count(text) : !run_eps(text))
      throw error(status::input_invalid, where + (count ? " is not a count (a whole number, 0 or more)" : " is not a positive number") +
                                             " (the file was changed after urbandict wrote it)");
  }
  auto parsed = [&](const std::string& name) {
    const auto found = out.run.find(name);
    if (found == out.run.end()) return nlohmann::json();
    nlohmann::json j = nlohmann::json::parse(found->second, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("algorithm") || !j.contains("parameters") || !j["parameters"].is_object())
      throw error(status::input_invalid, run.what() + ": its '" + name + "' row is not a urbandict request");
    return j;
  };
  out.request = parsed("request");
  if (out.request.is_null()) throw error(status::input_invalid, run.what() + " has no 'request' row: not a urbandict result");
  const nlohmann::json build = parsed("build.request");
  out.build_parameters = build.is_null() ? out.request["parameters"] : build["parameters"];
}

}  // namespace

result_dataset read_result(const std::string& path) {
  gdal_error_capture gdal_errors;
  VSIStatBufL stat{};
  if (VSIStatL(path.c_str(), &stat) != 0) throw error(status::input_open, "result '" + path + "' does not exist");
  check_not_special_file(path, "result");
  std::unique_ptr<GDALDataset, dataset_closer> ds(
      GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY | GDAL_OF_VERBOSE_ERROR, nullptr, nullptr, nullptr));
  if (!ds) throw error(status::input_open, "result '" + path + "' cannot be opened as a vector data source" + gdal_says(gdal_errors));
  result_dataset out;
  out.path = path;
  read_run(*ds, path, out, gdal_errors);

  {
    layer_reader l(*ds, path, "structures");
    const int id = l.field("structure_id"), source = l.field("source"), source_fid = l.field("source_fid"), parcels = l.field("parcel_fids"),
              buildings = l.field("building_fids"), count = l.field("building_count"), area = l.field("area_m2"), perimeter = l.field("perimeter_m"),
              building_area = l.field("building_area_m2"), height = l.field("height_m"), max_height = l.field("max_height_m"),
              scale = l.field("scale_factor");
    out.crs_wkt = crs_wkt_of(l.layer());
    l.each(gdal_errors, [&](const OGRFeature& f) {
      out.structures.push_back({f.GetFID(), f.GetFieldAsInteger64(id), f.GetFieldAsInteger64(source_fid), f.GetFieldAsInteger64(count),
                                f.GetFieldAsString(source), f.GetFieldAsString(parcels), f.GetFieldAsString(buildings), f.GetFieldAsDouble(area),
                                f.GetFieldAsDouble(perimeter), f.GetFieldAsDouble(building_area), optional_real(f, height),
                                optional_real(f, max_height), optional_real(f, scale), geometry_of(f)});
    });
  }
  {
    layer_reader l(*ds, path, "dictionary");
    const int word = l.field("word_id"), structure = l.field("structure_id"), source_fid = l.field("source_fid"), parcels = l.field("parcel_fids"),
              members = l.field("member_count"), max_error = l.field("max_error_m"), mean_error = l.field("mean_error_m"), area = l.field("area_m2"),
              buildings = l.field("building_count"), height = l.field("height_m"), cluster = l.field("cluster_id");
    l.each(gdal_errors, [&](const OGRFeature& f) {
      out.words.push_back({f.GetFID(), f.GetFieldAsInteger64(word), f.GetFieldAsInteger64(structure), f.GetFieldAsInteger64(source_fid),
                           f.GetFieldAsInteger64(members), f.GetFieldAsInteger64(buildings), f.GetFieldAsInteger64(cluster),
                           f.GetFieldAsString(parcels), f.GetFieldAsDouble(max_error), f.GetFieldAsDouble(mean_error), f.GetFieldAsDouble(area),
                           optional_real(f, height), geometry_of(f)});
    });
  }
  {
    layer_reader l(*ds, path, "instances");
    const int structure = l.field("structure_id"), parcel = l.field("parcel_fid"), parcels = l.field("parcel_fids"), word = l.field("word_id"),
              rotation = l.field("rotation_deg"), mirrored = l.field("mirrored"), dx = l.field("dx"), dy = l.field("dy"), err = l.field("error_m"),
              parcel_err = l.field("parcel_error_m"), building_err = l.field("building_error_m"), iou = l.field("iou"),
              hausdorff = l.field("hausdorff_m"), cluster = l.field("cluster_id");
    l.each(gdal_errors, [&](const OGRFeature& f) {
      out.instances.push_back({f.GetFID(), f.GetFieldAsInteger64(structure), f.GetFieldAsInteger64(parcel), f.GetFieldAsInteger64(word),
                               f.GetFieldAsInteger64(cluster), f.GetFieldAsString(parcels), f.GetFieldAsDouble(rotation), f.GetFieldAsDouble(dx),
                               f.GetFieldAsDouble(dy), f.GetFieldAsDouble(err), f.GetFieldAsDouble(parcel_err), f.GetFieldAsDouble(building_err),
                               f.GetFieldAsInteger(mirrored) != 0, optional_real(f, iou), optional_real(f, hausdorff), geometry_of(f)});
    });
  }
  {
    layer_reader l(*ds, path, "instance_buildings");
    const int structure = l.field("structure_id"), word = l.field("word_id"), building = l.field("word_building_fid"), height = l.field("height_m");
    l.each(gdal_errors, [&](const OGRFeature& f) {
      out.instance_buildings.push_back({f.GetFID(), f.GetFieldAsInteger64(structure), f.GetFieldAsInteger64(word), f.GetFieldAsInteger64(building),
                                        optional_real(f, height), geometry_of(f)});
    });
  }
  {
    layer_reader l(*ds, path, "clusters");
    const int cluster = l.field("cluster_id"), words = l.field("word_count"), structures = l.field("structure_count"),
              served = l.field("structures_served"), radius = l.field("radius_m"), ids = l.field("word_ids");
    l.each(gdal_errors, [&](const OGRFeature& f) {
      out.clusters.push_back({f.GetFID(), f.GetFieldAsInteger64(cluster), f.GetFieldAsInteger64(words), f.GetFieldAsInteger64(structures),
                              f.GetFieldAsInteger64(served), f.GetFieldAsDouble(radius), f.GetFieldAsString(ids), geometry_of(f)});
    });
  }
  // Derived from the clusters, and younger than the other layers: a result without it is read
  // all the same, with no acquisition sites.
  if (ds->GetLayerByName("acquisition_sites") != nullptr) {
    layer_reader l(*ds, path, "acquisition_sites");
    const int rank = l.field("rank"), cluster = l.field("cluster_id"), words = l.field("word_count"), served = l.field("structures_served"),
              radius = l.field("radius_m"), per_m = l.field("served_per_m"), cumulative = l.field("cumulative_served"),
              share = l.field("cumulative_share");
    l.each(gdal_errors, [&](const OGRFeature& f) {
      out.acquisition_sites.push_back({f.GetFID(), f.GetFieldAsInteger64(rank), f.GetFieldAsInteger64(cluster), f.GetFieldAsInteger64(words),
                                       f.GetFieldAsInteger64(served), f.GetFieldAsInteger64(cumulative), f.GetFieldAsDouble(radius),
                                       f.GetFieldAsDouble(share), optional_real(f, per_m), geometry_of(f)});
    });
  }
  {
    layer_reader l(*ds, path, "class_tree");
    const int node = l.field("node"), parent = l.field("parent"), rep = l.field("representative"), rep_fid = l.field("representative_fid"),
              members = l.field("members"), formed = l.field("formed_at_error_m"), step = l.field("step");
    l.each(gdal_errors, [&](const OGRFeature& f) {
      out.class_tree.push_back({f.GetFieldAsInteger64(node), f.IsFieldSetAndNotNull(parent) ? f.GetFieldAsInteger64(parent) : 0,
                                f.GetFieldAsInteger64(rep), f.GetFieldAsInteger64(rep_fid), f.GetFieldAsInteger64(members), f.GetFieldAsInteger64(step),
                                f.GetFieldAsDouble(formed)});
    });
  }
  {
    layer_reader l(*ds, path, "steps");
    const int step = l.field("step"), kind = l.field("kind"), cost = l.field("cost"), key = l.field("queue_key"), words = l.field("words"),
              clusters = l.field("clusters"), sites = l.field("word_sites"), radius = l.field("mean_site_radius_m"),
              instancing = l.field("instancing_benefit"), clustering = l.field("clustering_benefit");
    l.each(gdal_errors, [&](const OGRFeature& f) {
      out.steps.push_back({f.GetFieldAsInteger64(step), f.GetFieldAsInteger64(words), f.GetFieldAsInteger64(clusters), f.GetFieldAsInteger64(sites),
                           f.GetFieldAsString(kind), f.GetFieldAsDouble(cost), f.GetFieldAsDouble(key), f.GetFieldAsDouble(radius),
                           f.GetFieldAsDouble(instancing), f.GetFieldAsDouble(clustering)});
    });
  }
  return out;
}

}  // namespace urbandict::io
