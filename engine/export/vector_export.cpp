#include "export/vector_export.hpp"

#include <algorithm>
#include <filesystem>
#include <map>

#include <cpl_conv.h>
#include <gdal_priv.h>
#include <ogrsf_frmts.h>

#include "core/error.hpp"
#include "export/result_layers.hpp"
#include "io/checked_vsi.hpp"
#include "io/gdal_errors.hpp"
#include "io/qgis_project.hpp"
#include "io/thread_option.hpp"
#include "request/schemas.hpp"

namespace urbandict::exporting {
namespace {

// The fields of urbandict's layers longer than a Shapefile's 10 characters, and their short
// names (documented in docs/export.md). Unique within every layer.
const std::map<std::string, std::string>& shapefile_names() {
  static const std::map<std::string, std::string> names = {
      {"structure_id", "struct_id"},        {"parcel_fids", "parcel_fds"},      {"building_fids", "bldg_fids"},
      {"building_count", "bldg_count"},     {"perimeter_m", "perim_m"},         {"building_area_m2", "bldg_area"},
      {"max_height_m", "max_hgt_m"},        {"scale_factor", "scale_fac"},      {"member_count", "members"},
      {"max_error_m", "max_err_m"},         {"mean_error_m", "mean_err_m"},     {"rotation_deg", "rot_deg"},
      {"parcel_error_m", "parc_err_m"},     {"building_error_m", "bldg_err_m"}, {"hausdorff_m", "hausdorf_m"},
      {"word_building_fid", "word_bldg"},   {"structure_count", "struct_cnt"},  {"structures_served", "served"},
      {"representative", "repr"},           {"representative_fid", "repr_fid"}, {"formed_at_error_m", "formed_err"},
      {"mean_site_radius_m", "site_rad_m"}, {"instancing_benefit", "inst_benef"}, {"clustering_benefit", "clus_benef"}};
  return names;
}

struct driver_choice {
  const char* driver;
  std::vector<std::string> layer_options;
};

driver_choice driver_for(vector_format format) {
  switch (format) {
    case vector_format::gpkg: return {"GPKG", {}};
    case vector_format::shapefile: return {"ESRI Shapefile", {"ENCODING=UTF-8"}};
    // RFC7946=NO: the result's CRS is kept (written as the "crs" member) instead of WGS 84.
    case vector_format::geojson: return {"GeoJSON", {"RFC7946=NO"}};
    case vector_format::csv: return {"CSV", {"GEOMETRY=AS_WKT", "CREATE_CSVT=YES"}};
  }
  return {"GPKG", {}};
}

// A Shapefile holds one geometry type: a layer of mixed types (rejected) keeps its attributes only.
OGRwkbGeometryType target_geometry(vector_format format, OGRwkbGeometryType source) {
  if (format == vector_format::shapefile && wkbFlatten(source) == wkbUnknown) return wkbNone;
  return source;
}

std::int64_t copy_layer(OGRLayer& source, GDALDataset& target, const std::string& name, vector_format format, nlohmann::json& renamed,
                        const progress& progress) {
  io::gdal_error_capture gdal_errors;
  const driver_choice d = driver_for(format);
  OGRFeatureDefn* defn = source.GetLayerDefn();
  const OGRwkbGeometryType type = target_geometry(format, source.GetGeomType());
  CPLStringList options;
  for (const auto& o : d.layer_options) options.AddString(o.c_str());
  if (format == vector_format::gpkg) {
    if (const char* description = source.GetMetadataItem("DESCRIPTION")) options.SetNameValue("DESCRIPTION", description);
  }
  OGRSpatialReference* srs = type == wkbNone || source.GetSpatialRef() == nullptr ? nullptr : source.GetSpatialRef()->Clone();
  OGRLayer* layer = target.CreateLayer(name.c_str(), srs, type, options.List());
  if (srs != nullptr) srs->Release();
  if (layer == nullptr) throw error(status::output, "layer '" + name + "': cannot be created" + io::gdal_says(gdal_errors));
  std::vector<std::string> taken;
  nlohmann::json changes = nlohmann::json::object();
  for (int i = 0; i < defn->GetFieldCount(); ++i) {
    OGRFieldDefn field(defn->GetFieldDefn(i));
    if (format == vector_format::shapefile) {
      const std::string short_name = shapefile_field_name(field.GetNameRef(), taken);
      if (short_name != field.GetNameRef()) changes[field.GetNameRef()] = short_name;
      field.SetName(short_name.c_str());
      taken.push_back(short_name);
    }
    if (layer->CreateField(&field, FALSE) != OGRERR_NONE)
      throw error(status::output, "layer '" + name + "': cannot create field '" + field.GetNameRef() + "'" + io::gdal_says(gdal_errors));
  }
  if (!changes.empty()) renamed[name] = changes;
  std::vector<int> map(static_cast<std::size_t>(defn->GetFieldCount()));
  for (int i = 0; i < defn->GetFieldCount(); ++i) map[static_cast<std::size_t>(i)] = i;
  const GIntBig total = source.GetFeatureCount();
  std::int64_t written = 0;
  if (layer->StartTransaction() != OGRERR_NONE) throw error(status::output, "layer '" + name + "': cannot start writing" + io::gdal_says(gdal_errors));
  source.ResetReading();
  for (auto& feature : source) {
    OGRFeature copy(layer->GetLayerDefn());
    copy.SetFieldsFrom(feature.get(), map.data(), FALSE);
    if (type != wkbNone && feature->GetGeometryRef() != nullptr) copy.SetGeometry(feature->GetGeometryRef());
    // The GeoPackage keeps the result's FIDs (dictionary.fid = word_id); the others number their own.
    if (format == vector_format::gpkg) copy.SetFID(feature->GetFID());
    if (layer->CreateFeature(&copy) != OGRERR_NONE)
      throw error(status::output, "layer '" + name + "', feature " + std::to_string(feature->GetFID()) + ": cannot be written" + io::gdal_says(gdal_errors));
    ++written;
    if (written % 1024 == 0 && total > 0) progress.report(static_cast<double>(written) / static_cast<double>(total), "export " + name);
  }
  if (layer->CommitTransaction() != OGRERR_NONE) throw error(status::output, "layer '" + name + "': cannot be committed" + io::gdal_says(gdal_errors));
  return written;
}

struct dataset_deleter {
  void operator()(GDALDataset* ds) const noexcept {
    if (ds != nullptr) GDALClose(ds);
  }
};

// The file formats are written through the checked file system (io/checked_vsi.hpp), which
// sees the failed writes GDAL's drivers do not report; a GeoPackage is SQLite's, which does.
std::unique_ptr<GDALDataset, dataset_deleter> create_dataset(vector_format format, const std::string& path) {
  io::gdal_error_capture gdal_errors;
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName(driver_for(format).driver);
  if (driver == nullptr) throw error(status::output, std::string("GDAL has no ") + driver_for(format).driver + " driver");
  const std::string written = format == vector_format::gpkg ? path : io::checked_path(path);
  std::unique_ptr<GDALDataset, dataset_deleter> ds(driver->Create(written.c_str(), 0, 0, 0, GDT_Unknown, nullptr));
  if (!ds) throw error(status::output, "cannot create '" + path + "'" + io::gdal_says(gdal_errors));
  return ds;
}

// Closes a written dataset: what GDAL says while it flushes and closes (SQLite's "database or
// disk is full") is an error, not lost in a destructor.
void close_dataset(std::unique_ptr<GDALDataset, dataset_deleter>& ds, const std::string& target) {
  if (!ds) return;
  io::gdal_error_capture gdal_errors;
  ds->FlushCache();
  GDALClose(ds.release());
  if (!gdal_errors.last_error().empty()) throw error(status::output, "cannot write output '" + target + "'" + io::gdal_says(gdal_errors));
}

// A small file of the export (a .qml) through the checked file system.
void write_small_file(const std::string& path, const std::string& bytes, const std::string& target) {
  VSILFILE* f = VSIFOpenL(io::checked_path(path).c_str(), "wb");
  if (f == nullptr) throw error(status::output, "cannot write output '" + target + "': cannot create '" + path + "'");
  VSIFWriteL(bytes.data(), 1, bytes.size(), f);  // a failure is recorded by the checked file system
  VSIFCloseL(f);
}

// The result's default QGIS styles go with the layers: in a GeoPackage as its layer_styles
// rows (QGIS applies them on load); beside a file as <file>.qml, the default style QGIS
// looks for next to any file layer. A result without styles exports without them. Returns
// each copied layer's style (QML).
std::map<std::string, std::string> copy_styles(GDALDataset& source, const std::vector<std::string>& layers, vector_format format,
                                               bool into_directory, const staged_output& out, GDALDataset* shared) {
  std::map<std::string, std::string> copied;
  OGRLayer* styles = source.GetLayerByName("layer_styles");
  if (styles == nullptr) return copied;
  io::gdal_error_capture gdal_errors;
  std::string filter;
  for (const auto& name : layers) filter += (filter.empty() ? "" : ",") + ("'" + name + "'");
  if (styles->SetAttributeFilter(("f_table_name IN (" + filter + ") AND useAsDefault = 1").c_str()) != OGRERR_NONE)
    throw error(status::input_invalid, "the result's layer_styles table cannot be read" + io::gdal_says(gdal_errors));
  if (format == vector_format::gpkg) {
    CPLStringList options;
    options.SetNameValue("FID", "id");
    OGRLayer* target = shared->CreateLayer("layer_styles", nullptr, wkbNone, options.List());
    if (target == nullptr) throw error(status::output, "layer 'layer_styles': cannot be created" + io::gdal_says(gdal_errors));
    OGRFeatureDefn* defn = styles->GetLayerDefn();
    for (int i = 0; i < defn->GetFieldCount(); ++i)
      if (target->CreateField(defn->GetFieldDefn(i), FALSE) != OGRERR_NONE)
        throw error(status::output, "layer 'layer_styles': cannot create its fields" + io::gdal_says(gdal_errors));
    for (auto& row : *styles) {
      copied[row->GetFieldAsString("f_table_name")] = row->GetFieldAsString("styleQML");
      OGRFeature copy(target->GetLayerDefn());
      copy.SetFrom(row.get(), FALSE);
      if (target->CreateFeature(&copy) != OGRERR_NONE) throw error(status::output, "layer 'layer_styles': cannot be written" + io::gdal_says(gdal_errors));
    }
  } else {
    for (auto& row : *styles) {
      const std::string layer = row->GetFieldAsString("f_table_name");
      copied[layer] = row->GetFieldAsString("styleQML");
      const std::string file = into_directory ? out.staged(layer + ".qml")
                                              : (std::filesystem::path(out.staged_target()).replace_extension(".qml")).string();
      write_small_file(file, row->GetFieldAsString("styleQML"), out.target());
    }
  }
  styles->SetAttributeFilter(nullptr);
  return copied;
}

// A GeoPackage export carries the map as the build's result does: a QGIS project in the file,
// named after it, of the exported layers that have a style (qgis_project.hpp), so a planner
// who receives only the export opens it as a map. Its CRS is that of the map's top layer.
void store_project(GDALDataset& source, const std::vector<std::string>& layers, const std::map<std::string, std::string>& styles,
                   const staged_output& out) {
  std::string crs_wkt;
  for (const auto& name : io::map_order(layers)) {
    OGRLayer* layer = source.GetLayerByName(name.c_str());
    if (layer == nullptr || layer->GetSpatialRef() == nullptr || !styles.count(name)) continue;
    char* wkt = nullptr;
    layer->GetSpatialRef()->exportToWkt(&wkt, nullptr);
    crs_wkt = wkt != nullptr ? wkt : "";
    CPLFree(wkt);
    break;
  }
  io::store_map_project(out.staged_target(), out.target(), crs_wkt, layers, styles);
}

}  // namespace

std::string shapefile_field_name(const std::string& name, const std::vector<std::string>& taken) {
  const auto& table = shapefile_names();
  const auto known = table.find(name);
  std::string candidate = known != table.end() ? known->second : name.substr(0, 10);
  for (int n = 1; std::find(taken.begin(), taken.end(), candidate) != taken.end(); ++n) {
    const std::string suffix = std::to_string(n);
    candidate = name.substr(0, 10 - suffix.size()) + suffix;
  }
  return candidate;
}

bool one_layer_per_file(vector_format format) { return format != vector_format::gpkg; }

const char* extension_of(vector_format format) {
  switch (format) {
    case vector_format::gpkg: return ".gpkg";
    case vector_format::shapefile: return ".shp";
    case vector_format::geojson: return ".geojson";
    case vector_format::csv: return ".csv";
  }
  return ".gpkg";
}

std::vector<std::string> files_written(vector_format format, const std::vector<std::string>& layers, bool into_directory,
                                       const std::string& target) {
  std::vector<std::string> stems;
  if (into_directory) stems = layers;
  else stems.push_back(std::filesystem::path(target).stem().string());
  std::vector<std::string> sidecars = {extension_of(format)};
  if (format == vector_format::shapefile) sidecars.insert(sidecars.end(), {".shx", ".dbf", ".prj", ".cpg"});
  if (format == vector_format::csv) sidecars.insert(sidecars.end(), {".csvt", ".prj"});
  if (format != vector_format::gpkg) sidecars.push_back(".qml");
  std::vector<std::string> names;
  for (const auto& stem : stems)
    for (const auto& ext : sidecars) names.push_back(stem + ext);
  return names;
}

std::vector<std::string> layers_to_export(const std::string& result_path, const std::string& which) {
  if (which == "dictionary") return {"dictionary"};
  static const nlohmann::json declared = nlohmann::json::parse(request::embedded_schema("layers.json"))["layers"];
  const dataset_ptr ds = open_result(result_path);
  std::vector<std::string> names;
  for (int i = 0; i < ds->GetLayerCount(); ++i) {
    const std::string name = ds->GetLayer(i)->GetName();
    // The related tables' mapping tables are not layers of ours: the word_id and cluster_id
    // fields carry the same links in every format.
    if (declared.contains(name)) names.push_back(name);
  }
  return names;
}

nlohmann::json export_vector_layers(const std::string& result_path, const std::vector<std::string>& layers, vector_format format,
                                    bool into_directory, staged_output& out, nlohmann::json& renamed, const progress& progress) {
  const dataset_ptr source = open_result(result_path);
  const io::checked_writes checked(std::filesystem::path(out.staged("x")).parent_path().string());
  // GeoPackage records "now" in gpkg_contents; a fixed date keeps the same export the same bytes.
  const io::thread_option fixed_date("OGR_CURRENT_DATE", "2000-01-01T00:00:00.000Z");
  nlohmann::json written = nlohmann::json::array();
  // A driver that fails on a full disk says something of its own ("cannot be written", "file
  // is corrupt"): the OS error the checked file system recorded is the cause, and is reported.
  try {
    std::unique_ptr<GDALDataset, dataset_deleter> shared;
    if (!into_directory || !one_layer_per_file(format)) shared = create_dataset(format, out.staged_target());
    for (std::size_t i = 0; i < layers.size(); ++i) {
      const std::string& name = layers[i];
      OGRLayer* layer = source->GetLayerByName(name.c_str());
      if (layer == nullptr) throw error(status::input_invalid, "result '" + result_path + "': has no layer '" + name + "'");
      const auto step = progress.sub(static_cast<double>(i) / static_cast<double>(layers.size()), static_cast<double>(i + 1) / static_cast<double>(layers.size()));
      std::int64_t count = 0;
      if (shared) {
        count = copy_layer(*layer, *shared, name, format, renamed, step);
      } else {
        auto own = create_dataset(format, out.staged(name + extension_of(format)));
        count = copy_layer(*layer, *own, name, format, renamed, step);
        close_dataset(own, out.target());
      }
      written.push_back({{"name", name}, {"features", count}});
    }
    const auto styles = copy_styles(*source, layers, format, into_directory, out, shared.get());
    close_dataset(shared, out.target());
    if (format == vector_format::gpkg) store_project(*source, layers, styles, out);
    checked.check(out.target());
  } catch (const error&) {
    checked.check(out.target());
    throw;
  }
  return written;
}

}  // namespace urbandict::exporting
