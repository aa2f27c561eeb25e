#include "io/vector_source.hpp"

#include <memory>

#include <cpl_conv.h>
#include <nlohmann/json.hpp>
#include <cpl_vsi.h>
#include <gdal_priv.h>
#include <ogrsf_frmts.h>

#include "core/error.hpp"
#include "core/utf8.hpp"
#include "io/file_output.hpp"
#include "io/gdal_errors.hpp"

namespace urbandict::io {
namespace {

// Whether a layer's spatial reference is a CRS at all. A GeoPackage's srs_id 0 and -1 are the
// standard's "undefined geographic" and "undefined Cartesian" SRS, which is what ogr2ogr writes
// for a source with no CRS; GDAL hands them back as spatial references of those names, and
// taken as CRSs, every coordinate of a projected layer falls outside the first, so the layer
// counts as declaring none (assume_crs applies).
bool declares_a_crs(const OGRSpatialReference* srs) {
  if (srs == nullptr) return false;
  const char* name = srs->GetName();
  return name == nullptr || (!EQUAL(name, "Undefined geographic SRS") && !EQUAL(name, "Undefined Cartesian SRS"));
}

// Whether a JSON file names a CRS in a top-level "crs" member (not null). GDAL's GeoJSON
// driver gives a file without one WGS 84, the same spatial reference as a file that names
// CRS84 itself, so only the file tells the two apart. A file that cannot be read whole (GDAL
// opened it some other way) counts as declaring one: no warning is better than a wrong one.
class crs_member_finder : public nlohmann::json_sax<nlohmann::json> {
public:
  bool found = false;

  bool null() override { return value(false); }
  bool boolean(bool) override { return value(true); }
  bool number_integer(number_integer_t) override { return value(true); }
  bool number_unsigned(number_unsigned_t) override { return value(true); }
  bool number_float(number_float_t, const string_t&) override { return value(true); }
  bool string(string_t&) override { return value(true); }
  bool binary(binary_t&) override { return value(true); }
  bool start_object(std::size_t) override { return open(); }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(); }
  bool end_array() override { return close(); }
  bool key(string_t& k) override {
    m_pending = m_depth == 1 && k == "crs";
    return true;
  }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override { return false; }

private:
  // false stops the parse: the answer is known once the member's value starts.
  bool value(bool declares) {
    if (!m_pending) return true;
    found = declares;
    m_pending = false;
    return !found;
  }
  bool open() {
    if (m_pending) return value(true);
    ++m_depth;
    return true;
  }
  bool close() {
    --m_depth;
    return true;
  }
  int m_depth = 0;
  bool m_pending = false;
};

bool json_names_a_crs(const std::string& path) {
  GByte* bytes = nullptr;
  vsi_l_offset size = 0;
  if (!VSIIngestFile(nullptr, path.c_str(), &bytes, &size, -1)) return true;
  crs_member_finder finder;
  const char* text = reinterpret_cast<const char*>(bytes);
  const bool complete = nlohmann::json::sax_parse(text, text + size, &finder);
  VSIFree(bytes);
  return finder.found || !complete;
}

struct dataset_closer {
  void operator()(GDALDataset* ds) const noexcept { GDALClose(ds); }
};

// A name in quotes for a message, each byte that is not part of well-formed UTF-8 shown as
// \xNN: a message is UTF-8, and the escape shows the user which bytes are wrong.
std::string in_quotes(const std::string& s) {
  std::string out = "'";
  for (std::size_t i = 0; i < s.size();) {
    const std::size_t n = utf8_sequence_length(s, i);
    if (n == 0) {
      static const char hex[] = "0123456789ABCDEF";
      const auto byte = static_cast<unsigned char>(s[i]);
      out += std::string("\\x") + hex[byte >> 4] + hex[byte & 0xF];
      ++i;
    } else {
      out.append(s, i, n);
      i += n;
    }
  }
  return out + "'";
}

bool is_polygonal_or_unknown(OGRwkbGeometryType type) {
  switch (wkbFlatten(type)) {
    case wkbPolygon: case wkbMultiPolygon: case wkbCurvePolygon: case wkbMultiSurface:
    case wkbSurface: case wkbPolyhedralSurface: case wkbTIN: case wkbTriangle:
    case wkbUnknown: case wkbGeometryCollection:
      return true;
    default:
      return false;
  }
}

OGRLayer* choose_layer(GDALDataset& ds, const std::string& role, const std::string& what, const std::string& wanted) {
  std::string names;
  for (int i = 0; i < ds.GetLayerCount(); ++i) names += (i ? ", " : "") + in_quotes(ds.GetLayer(i)->GetName());
  if (ds.GetLayerCount() == 0) throw error(status::input_invalid, what + " has no vector layers");
  if (!wanted.empty()) {
    OGRLayer* layer = ds.GetLayerByName(wanted.c_str());
    if (layer == nullptr) throw error(status::input_open, what + " has no layer " + in_quotes(wanted) + " (its layers: " + names + ")");
    return layer;
  }
  if (ds.GetLayerCount() > 1)
    throw error(status::input_invalid, what + " has " + std::to_string(ds.GetLayerCount()) + " layers (" + names +
                                           "): name the one to read (parameter " + role + "_layer, --" + role + "-layer)");
  return ds.GetLayer(0);
}

int numeric_field_index(OGRLayer& layer, const std::string& what, const std::string& field) {
  OGRFeatureDefn* defn = layer.GetLayerDefn();
  const int index = defn->GetFieldIndex(field.c_str());
  if (index < 0) {
    std::string names;
    for (int i = 0; i < defn->GetFieldCount(); ++i) names += (i ? ", " : "") + in_quotes(defn->GetFieldDefn(i)->GetNameRef());
    throw error(status::input_invalid, what + " has no field " + in_quotes(field) + " (its fields: " + (names.empty() ? "none" : names) + ")");
  }
  const OGRFieldType type = defn->GetFieldDefn(index)->GetType();
  if (type != OFTInteger && type != OFTInteger64 && type != OFTReal)
    throw error(status::input_invalid, what + ": field " + in_quotes(field) + " is of type " +
                                           OGRFieldDefn::GetFieldTypeName(type) + ", not a number");
  return index;
}

}  // namespace

std::optional<std::int64_t> count_features(const std::string& role, const request::vector_source& source) {
  gdal_error_capture gdal_errors;
  std::unique_ptr<GDALDataset, dataset_closer> ds(GDALDataset::Open(source.path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY, nullptr, nullptr, nullptr));
  if (!ds) return std::nullopt;
  try {
    OGRLayer* layer = choose_layer(*ds, role, source.path, source.layer);
    if (!layer->TestCapability(OLCFastFeatureCount)) return std::nullopt;
    return layer->GetFeatureCount(FALSE);
  } catch (const error&) {
    return std::nullopt;
  }
}

vector_layer read_vector_layer(const std::string& role, const request::vector_source& source,
                               const read_options& options, const progress& progress) {
  gdal_error_capture gdal_errors;
  const std::string file_what = role + " source " + in_quotes(source.path);
  check_input_exists(source.path, file_what);
  check_not_special_file(source.path, role);
  std::unique_ptr<GDALDataset, dataset_closer> ds(GDALDataset::Open(
      source.path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY | GDAL_OF_VERBOSE_ERROR, nullptr, nullptr, nullptr));
  if (!ds) throw error(status::input_open, file_what + " cannot be opened as a vector data source" + gdal_says(gdal_errors));

  OGRLayer* layer = choose_layer(*ds, role, file_what, source.layer);
  vector_layer out;
  out.role = role;
  out.path = source.path;
  out.layer = layer->GetName();
  // The layer's name goes into the report (JSON) and the result's run table, which hold UTF-8
  // only: a name in another encoding is refused here, before anything is written.
  if (!is_utf8(out.layer))
    throw error(status::input_invalid, file_what + ": its layer name " + in_quotes(out.layer) +
                                           " is not UTF-8 (rename the layer, e.g. with ogr2ogr -nln, or give the encoding GDAL should read it in)");
  out.driver = ds->GetDriver() != nullptr ? ds->GetDriver()->GetDescription() : "";
  const std::string what = role + " layer " + in_quotes(out.layer) + " of " + in_quotes(source.path);
  const OGRwkbGeometryType declared = layer->GetGeomType();
  out.geometry_type = OGRGeometryTypeToName(declared);
  if (declared == wkbNone) throw error(status::input_invalid, what + " has no geometry column");
  if (!is_polygonal_or_unknown(declared))
    throw error(status::input_invalid, what + " holds " + out.geometry_type + " geometries; " + role + " must be polygons");

  OGRSpatialReference srs;
  const OGRSpatialReference* declared_srs = declares_a_crs(layer->GetSpatialRef()) ? layer->GetSpatialRef() : nullptr;
  // RFC 7946: GeoJSON coordinates are WGS 84 longitude/latitude, and the TopoJSON files
  // GDAL reads are too. A file of either that declares no CRS is taken so, whatever
  // assume_crs says (that is for the formats without such a rule), and the report says so.
  // GDAL already gives a GeoJSON WGS 84; a TopoJSON it gives none.
  const bool json_without_crs = (out.driver == "GeoJSON" && !json_names_a_crs(source.path)) || (out.driver == "TopoJSON" && declared_srs == nullptr);
  if (json_without_crs) {
    srs.importFromEPSG(4326);
    OGREnvelope extent;
    if (layer->GetExtent(&extent, TRUE) == OGRERR_NONE && (extent.MinX < -180 || extent.MaxX > 180 || extent.MinY < -90 || extent.MaxY > 90))
      throw error(status::input_invalid, what + " declares no CRS, so it is WGS 84 longitude/latitude (RFC 7946), but its coordinates reach (" +
                                             std::to_string(extent.MinX) + ", " + std::to_string(extent.MinY) + ") - (" + std::to_string(extent.MaxX) +
                                             ", " + std::to_string(extent.MaxY) + "), outside -180..180, -90..90: assign the file its CRS (ogr2ogr -a_srs EPSG:...)");
    out.crs_note = role + ": " + in_quotes(source.path) + " (" + out.driver + ") declares no CRS: its coordinates were taken as WGS 84 longitude/latitude (EPSG:4326), as RFC 7946 defines GeoJSON" +
                   (out.driver == "TopoJSON" ? std::string(", the format TopoJSON encodes") : std::string());
  } else if (declared_srs != nullptr) {
    srs = *declared_srs;
  } else if (!options.assume_crs.empty()) {
    if (srs.SetFromUserInput(options.assume_crs.c_str()) != OGRERR_NONE)
      throw error(status::bad_request, "parameters.assume_crs: " + in_quotes(options.assume_crs) + " is not a CRS PROJ knows" + gdal_says(gdal_errors));
  } else {
    throw error(status::input_invalid, what + " declares no CRS: assign one to the file (ogr2ogr -a_srs EPSG:...) or give assume_crs (--assume-crs EPSG:...)");
  }
  srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  out.crs = describe(srs);
  out.crs.assumed = declared_srs == nullptr || json_without_crs;

  std::unique_ptr<OGRCoordinateTransformation> to_target;
  if (options.target != nullptr) {
    OGRSpatialReference target;
    target.importFromWkt(options.target->wkt.c_str());
    target.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    if (!srs.IsSame(&target)) {
      to_target.reset(OGRCreateCoordinateTransformation(&srs, &target));
      if (!to_target)
        throw error(status::input_invalid, what + ": its CRS " + in_quotes(out.crs.name) + " cannot be transformed to " +
                                               in_quotes(options.target->name) + gdal_says(gdal_errors));
    }
  }

  const int field = options.numeric_field.empty() ? -1 : numeric_field_index(*layer, what, options.numeric_field);
  if (options.only_within) {
    const window& w = *options.only_within;
    double min_x = w.min_x, min_y = w.min_y, max_x = w.max_x, max_y = w.max_y;
    if (to_target) {
      // The rectangle in the target CRS, back into the layer's, densified along its edges.
      std::unique_ptr<OGRCoordinateTransformation> back(to_target->GetInverse());
      if (!back || !back->TransformBounds(w.min_x, w.min_y, w.max_x, w.max_y, &min_x, &min_y, &max_x, &max_y, 21))
        throw error(status::input_invalid, what + ": a partition's window cannot be taken into its CRS " + in_quotes(out.crs.name) + gdal_says(gdal_errors));
    }
    layer->SetSpatialFilterRect(min_x, min_y, max_x, max_y);
  }
  const GIntBig expected = layer->GetFeatureCount(FALSE);
  layer->ResetReading();
  gdal_errors.clear();
  std::int64_t read = 0;
  auto take = [&](const std::unique_ptr<OGRFeature>& feature) {
    vector_feature f;
    f.fid = feature->GetFID();
    if (field >= 0 && feature->IsFieldSetAndNotNull(field)) f.value = feature->GetFieldAsDouble(field);
    if (const OGRGeometry* g = feature->GetGeometryRef(); g != nullptr) {
      std::unique_ptr<OGRGeometry> linear(g->hasCurveGeometry() ? g->getLinearGeometry() : g->clone());
      // GEOS reads no polyhedral surfaces, TINs or triangles: their faces are polygons.
      if (const auto flat = wkbFlatten(linear->getGeometryType()); flat == wkbPolyhedralSurface || flat == wkbTIN || flat == wkbTriangle)
        linear.reset(OGRGeometryFactory::forceTo(linear.release(), wkbMultiPolygon));
      if (linear->Is3D() || linear->IsMeasured() || g->hasCurveGeometry()) out.curved_or_3d_flattened = true;
      linear->flattenTo2D();
      if (to_target && linear->transform(to_target.get()) != OGRERR_NONE) {
        f.problem = "cannot transform it to " + options.target->name + gdal_says(gdal_errors);
        if (options.each) options.each(f.fid, nullptr);
      } else if (options.each) {
        options.each(f.fid, linear.get());
      } else {
        f.wkb.resize(linear->WkbSize());
        linear->exportToWkb(wkbNDR, f.wkb.data(), wkbVariantIso);
      }
    } else if (options.each) {
      options.each(f.fid, nullptr);
    }
    if (!options.each) out.features.push_back(std::move(f));
    if (++read % 4096 == 0) progress.report(expected > 0 ? static_cast<double>(read) / static_cast<double>(expected) : 0.5, "reading " + role);
  };
  for (std::unique_ptr<OGRFeature> feature(layer->GetNextFeature()); feature; feature.reset(layer->GetNextFeature())) take(feature);
  for (const std::int64_t fid : options.also_fids)
    if (std::unique_ptr<OGRFeature> feature(layer->GetFeature(fid)); feature) take(feature);
  // A failure while reading means features were lost: stop rather than drop them silently.
  if (!gdal_errors.last_error().empty())
    throw error(status::input_invalid, what + " cannot be read completely (after " + std::to_string(read) + " features)" + gdal_says(gdal_errors));

  char** files = ds->GetFileList();
  for (char** f = files; f != nullptr && *f != nullptr; ++f)
    if (options.fingerprint) out.files.push_back(fingerprint_file(*f));
  // OGR reads a Shapefile without its .dbf as geometries with no fields: usable as shapes,
  // but worth a warning, since a lost .dbf is usually a copying mistake, not the intent.
  if (out.driver == "ESRI Shapefile" && EQUAL(CPLGetExtension(source.path.c_str()), "shp")) {
    bool dbf = false;
    for (char** f = files; f != nullptr && *f != nullptr; ++f) dbf = dbf || EQUAL(CPLGetExtension(*f), "dbf");
    out.shapefile_without_dbf = !dbf;
  }
  CSLDestroy(files);
  progress.report(1.0, "read " + role);
  return out;
}

}  // namespace urbandict::io
