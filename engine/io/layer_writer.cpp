#include "io/layer_writer.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <filesystem>
#include <memory>

#include <cpl_conv.h>
#include <gdal_priv.h>
#include <nlohmann/json.hpp>
#include <ogrsf_frmts.h>

#include "core/error.hpp"
#include "io/gdal_errors.hpp"
#include "request/schemas.hpp"

namespace urbandict::io {
namespace fs = std::filesystem;
namespace {

const nlohmann::json& layer_schema(const std::string& name) {
  static const nlohmann::json layers = nlohmann::json::parse(request::embedded_schema("layers.json"))["layers"];
  if (!layers.contains(name)) throw error(status::internal, "layer '" + name + "' is not declared in schemas/v1/layers.json");
  return layers[name];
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

// Flushes the file to disk so the rename publishes bytes that are really there.
void sync_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

}  // namespace

void check_output_target(const std::string& target, bool overwrite, const std::vector<std::string>& input_files) {
  const fs::path path(target);
  format_for(path);
  std::error_code ec;
  const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
  if (!fs::is_directory(parent, ec)) throw error(status::output, "output '" + target + "': the directory '" + parent.string() + "' does not exist");
  for (const auto& input : input_files) {
    if (fs::weakly_canonical(path, ec) == fs::weakly_canonical(input, ec) || (fs::exists(path, ec) && fs::equivalent(path, input, ec)))
      throw error(status::output, "output '" + target + "' is one of the inputs; urbandict never writes over its inputs");
  }
  if (fs::is_directory(path, ec)) throw error(status::output, "output '" + target + "' is a directory");
  if (fs::exists(path, ec) && !overwrite)
    throw error(status::output, "output '" + target + "' exists; give overwrite (--overwrite) to replace it");
  if (::access(parent.c_str(), W_OK) != 0) throw error(status::output, "output '" + target + "': no permission to write in '" + parent.string() + "'");
}

output_dataset::output_dataset(const std::string& target, bool overwrite, const std::vector<std::string>& input_files,
                               const std::string& crs_wkt)
    : m_target(target), m_crs_wkt(crs_wkt) {
  check_output_target(target, overwrite, input_files);
  const fs::path path(target);
  const format_choice format = format_for(path);
  m_driver = format.driver;
  std::error_code ec;
  const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");

  m_temporary = (parent / ("." + path.filename().string() + ".partial-" + std::to_string(::getpid()) + path.extension().string())).string();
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
  if (m_ds == nullptr) {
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

std::int64_t output_dataset::write_layer(const std::string& name, const std::vector<output_row>& rows) {
  gdal_error_capture gdal_errors;
  const nlohmann::json& schema = layer_schema(name);
  const OGRwkbGeometryType type = geometry_type(schema["geometry"]);
  OGRSpatialReference srs;
  srs.importFromWkt(m_crs_wkt.c_str());
  srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  CPLStringList options;
  if (m_driver == "GPKG") options.AddString(("DESCRIPTION=" + schema["description"].get<std::string>()).c_str());
  OGRLayer* layer = m_ds->CreateLayer(name.c_str(), type == wkbNone ? nullptr : &srs, type, options.List());
  if (layer == nullptr) throw error(status::output, "cannot create layer '" + name + "' in '" + m_target + "'" + gdal_says(gdal_errors));
  const auto& fields = schema["fields"];
  for (const auto& f : fields) {
    OGRFieldDefn defn(f["name"].get<std::string>().c_str(), field_type(f["type"]));
    if (layer->CreateField(&defn) != OGRERR_NONE)
      throw error(status::output, "cannot create field '" + f["name"].get<std::string>() + "' of layer '" + name + "'" + gdal_says(gdal_errors));
  }
  if (m_ds->StartTransaction() != OGRERR_NONE) throw error(status::output, "cannot write '" + m_target + "'" + gdal_says(gdal_errors));
  std::int64_t written = 0;
  for (const auto& row : rows) {
    OGRFeature feature(layer->GetLayerDefn());
    for (std::size_t i = 0; i < row.fields.size() && i < fields.size(); ++i) {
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
      if (OGRGeometryFactory::createFromWkb(row.wkb.data(), &srs, &g, row.wkb.size()) == OGRERR_NONE && g != nullptr) {
        if (type == wkbMultiPolygon) g = OGRGeometryFactory::forceToMultiPolygon(g);
        feature.SetGeometryDirectly(g);
      }
    }
    if (layer->CreateFeature(&feature) != OGRERR_NONE) {
      m_ds->RollbackTransaction();
      throw error(status::output, "cannot write feature " + std::to_string(written + 1) + " of layer '" + name + "' to '" + m_target + "'" + gdal_says(gdal_errors));
    }
    ++written;
  }
  if (m_ds->CommitTransaction() != OGRERR_NONE)
    throw error(status::output, "cannot write layer '" + name + "' to '" + m_target + "'" + gdal_says(gdal_errors));
  return written;
}

void output_dataset::commit() {
  gdal_error_capture gdal_errors;
  GDALClose(m_ds);
  m_ds = nullptr;
  if (!gdal_errors.last_error().empty()) throw error(status::output, "cannot finish writing '" + m_target + "'" + gdal_says(gdal_errors));
  sync_file(m_temporary);
  std::error_code ec;
  fs::rename(m_temporary, m_target, ec);
  if (ec) throw error(status::output, "cannot move the finished output to '" + m_target + "': " + ec.message());
  m_committed = true;
}

}  // namespace urbandict::io
