#include "io/raster_source.hpp"

#include <algorithm>
#include <cmath>

#include <GeographicLib/Geodesic.hpp>
#include <cpl_vsi.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include "core/error.hpp"
#include "io/file_output.hpp"
#include "io/gdal_errors.hpp"

namespace urbandict::io {
namespace {

// Ground distance between two points of the raster's CRS, through its geographic CRS.
std::optional<double> ground_distance(const OGRSpatialReference& srs, double x0, double y0, double x1, double y1) {
  std::unique_ptr<OGRSpatialReference> geographic(srs.CloneGeogCS());
  if (!geographic) return std::nullopt;
  geographic->SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  std::unique_ptr<OGRCoordinateTransformation> ct(OGRCreateCoordinateTransformation(&srs, geographic.get()));
  if (!ct) return std::nullopt;
  double xs[2] = {x0, x1}, ys[2] = {y0, y1};
  if (!ct->Transform(2, xs, ys)) return std::nullopt;
  // An inverse flattening of 0 means a sphere (flattening 0), as on Mars in IAU_2015.
  const double inverse_flattening = geographic->GetInvFlattening();
  const GeographicLib::Geodesic geodesic(geographic->GetSemiMajor(), inverse_flattening > 0 ? 1.0 / inverse_flattening : 0.0);
  double s12 = 0;
  geodesic.Inverse(ys[0], xs[0], ys[1], xs[1], s12);
  return s12;
}

}  // namespace

namespace {

// GDAL's PAM would write a .aux.xml beside the raster if anything computed statistics on it;
// an input must stay exactly as it was, so PAM is off for this thread while the raster is open.
void pam_off() { CPLSetThreadLocalConfigOption("GDAL_PAM_ENABLED", "NO"); }
void pam_restore() { CPLSetThreadLocalConfigOption("GDAL_PAM_ENABLED", nullptr); }

}  // namespace

raster_source::raster_source(const std::string& path) {
  pam_off();
  gdal_error_capture gdal_errors;
  const std::string what = "raster " + std::string("'") + path + "'";
  check_input_exists(path, what);
  check_not_special_file(path, "raster");
  m_ds = GDALDataset::Open(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY | GDAL_OF_VERBOSE_ERROR, nullptr, nullptr, nullptr);
  if (m_ds == nullptr) throw error(status::input_open, what + " cannot be opened as a raster" + gdal_says(gdal_errors));
  m_info.path = path;
  m_info.driver = m_ds->GetDriver() != nullptr ? m_ds->GetDriver()->GetDescription() : "";
  m_info.width = m_ds->GetRasterXSize();
  m_info.height = m_ds->GetRasterYSize();
  m_info.bands = m_ds->GetRasterCount();
  if (m_info.bands == 0) {
    GDALClose(m_ds);
    throw error(status::input_invalid, what + " has no raster bands");
  }
  const OGRSpatialReference* srs = m_ds->GetSpatialRef();
  if (srs == nullptr || m_ds->GetGeoTransform(m_info.geotransform) != CE_None) {
    GDALClose(m_ds);
    throw error(status::input_invalid, what + " is not georeferenced (no CRS or no geotransform)");
  }
  m_info.crs = describe(*srs);
  for (int b = 1; b <= m_info.bands; ++b) m_info.band_types.push_back(GDALGetDataTypeName(m_ds->GetRasterBand(b)->GetRasterDataType()));
  GDALRasterBand* band = m_ds->GetRasterBand(1);
  int has_nodata = 0;
  const double nodata = band->GetNoDataValue(&has_nodata);
  if (has_nodata) m_info.nodata = nodata;

  OGRSpatialReference traditional(*srs);
  traditional.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  const double* gt = m_info.geotransform;
  const double cx = gt[0] + gt[1] * m_info.width / 2.0 + gt[2] * m_info.height / 2.0;
  const double cy = gt[3] + gt[4] * m_info.width / 2.0 + gt[5] * m_info.height / 2.0;
  m_info.pixel_size_m = ground_distance(traditional, cx, cy, cx + gt[1], cy + gt[4]);
  for (int i = 0; i < band->GetOverviewCount(); ++i) {
    GDALRasterBand* overview = band->GetOverview(i);
    overview_info o;
    o.width = overview->GetXSize();
    o.height = overview->GetYSize();
    if (m_info.pixel_size_m) o.pixel_size_m = *m_info.pixel_size_m * m_info.width / std::max(o.width, 1);
    m_info.overviews.push_back(o);
  }
  std::sort(m_info.overviews.begin(), m_info.overviews.end(), [](const overview_info& a, const overview_info& b) { return a.width > b.width; });
  char** files = m_ds->GetFileList();
  for (char** f = files; f != nullptr && *f != nullptr; ++f) m_info.files.push_back(fingerprint_file(*f));
  CSLDestroy(files);
}

raster_source::~raster_source() {
  pam_off();
  if (m_ds != nullptr) GDALClose(m_ds);
  pam_restore();
}

int raster_source::level_for_step(double step_m) const {
  if (!m_info.pixel_size_m) return 0;
  int level = 0;
  for (std::size_t i = 0; i < m_info.overviews.size(); ++i)
    if (m_info.overviews[i].pixel_size_m && *m_info.overviews[i].pixel_size_m <= step_m) level = static_cast<int>(i) + 1;
  return level;
}

std::vector<std::optional<double>> raster_source::sample(const std::vector<double>& x, const std::vector<double>& y, int band_index, int level) const {
  std::vector<std::optional<double>> values(x.size());
  GDALRasterBand* band = m_ds->GetRasterBand(band_index);
  if (band == nullptr) return values;
  if (level > 0) {
    // Overviews are listed finest first in info(); find the band's overview of that size.
    const overview_info& wanted = m_info.overviews.at(static_cast<std::size_t>(level - 1));
    for (int i = 0; i < band->GetOverviewCount(); ++i)
      if (band->GetOverview(i)->GetXSize() == wanted.width) { band = band->GetOverview(i); break; }
  }
  const int w = band->GetXSize(), h = band->GetYSize();
  gdal_error_capture gdal_errors;
  double inverse[6];
  if (!GDALInvGeoTransform(const_cast<double*>(m_info.geotransform), inverse)) return values;
  const double sx = static_cast<double>(w) / m_info.width, sy = static_cast<double>(h) / m_info.height;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double px = (inverse[0] + inverse[1] * x[i] + inverse[2] * y[i]) * sx;
    const double py = (inverse[3] + inverse[4] * x[i] + inverse[5] * y[i]) * sy;
    if (!(px >= 0 && py >= 0 && px <= w && py <= h)) continue;
    // Bilinear between the four pixel centres around the point, clamped at the edges.
    const double u = std::clamp(px - 0.5, 0.0, static_cast<double>(w - 1));
    const double v = std::clamp(py - 0.5, 0.0, static_cast<double>(h - 1));
    const int i0 = std::min(static_cast<int>(u), std::max(w - 2, 0)), j0 = std::min(static_cast<int>(v), std::max(h - 2, 0));
    const int nx = std::min(2, w - i0), ny = std::min(2, h - j0);
    // Laid out as [row][column] with a row stride of 2 whatever nx and ny are, so a one-pixel
    // wide raster only needs its missing neighbour duplicated.
    double window[4] = {0, 0, 0, 0};
    // A read that fails is a broken file (truncated, corrupt), not nodata: stop rather than
    // treat the pixels it lost as uncovered.
    if (band->RasterIO(GF_Read, i0, j0, nx, ny, window, nx, ny, GDT_Float64, sizeof(double), 2 * sizeof(double), nullptr) != CE_None)
      throw error(status::input_invalid, "raster '" + m_info.path + "' cannot be read (band " + std::to_string(band_index) + ", pixel " +
                                             std::to_string(i0) + ", " + std::to_string(j0) + ")" + gdal_says(gdal_errors));
    if (nx == 1) { window[1] = window[0]; window[3] = window[2]; }
    if (ny == 1) { window[2] = window[0]; window[3] = window[1]; }
    bool masked = false;
    for (double value : window) masked = masked || !std::isfinite(value) || (m_info.nodata && value == *m_info.nodata);
    if (masked) continue;
    const double fu = std::clamp(u - i0, 0.0, 1.0), fv = std::clamp(v - j0, 0.0, 1.0);
    values[i] = (window[0] * (1 - fu) + window[1] * fu) * (1 - fv) + (window[2] * (1 - fu) + window[3] * fu) * fv;
  }
  return values;
}

std::vector<double> raster_source::read_window(int band_index, int column, int row, int width, int height) const {
  std::vector<double> values(static_cast<std::size_t>(std::max(width, 0)) * static_cast<std::size_t>(std::max(height, 0)));
  if (values.empty()) return values;
  GDALRasterBand* band = m_ds->GetRasterBand(band_index);
  gdal_error_capture gdal_errors;
  if (band == nullptr || column < 0 || row < 0 || column + width > m_info.width || row + height > m_info.height ||
      band->RasterIO(GF_Read, column, row, width, height, values.data(), width, height, GDT_Float64, 0, 0, nullptr) != CE_None)
    throw error(status::input_invalid, "raster '" + m_info.path + "' cannot be read (band " + std::to_string(band_index) + ", window " +
                                           std::to_string(column) + ", " + std::to_string(row) + ", " + std::to_string(width) + " x " +
                                           std::to_string(height) + ")" + gdal_says(gdal_errors));
  return values;
}

}  // namespace urbandict::io
