#include "similarity/image_signature.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <GeographicLib/GeodesicLine.hpp>

#include "core/error.hpp"

namespace urbandict::similarity {
namespace {

std::string name_of(const PJ* crs) {
  const char* name = crs != nullptr ? proj_get_name(crs) : nullptr;
  return name != nullptr ? name : "(unnamed)";
}

// Zero mean and unit variance over the valid samples; all invalid when fewer than 3 are valid
// or they are constant (a spread below a millionth of their magnitude is float rounding).
void normalise(std::vector<double>& v, std::vector<std::uint8_t>& valid) {
  std::size_t n = 0;
  double sum = 0, magnitude = 0;
  for (std::size_t i = 0; i < v.size(); ++i)
    if (valid[i]) {
      ++n;
      sum += v[i];
      magnitude = std::max(magnitude, std::abs(v[i]));
    }
  double mean = 0, variance = 0;
  if (n >= 3) {
    mean = sum / static_cast<double>(n);
    for (std::size_t i = 0; i < v.size(); ++i)
      if (valid[i]) variance += (v[i] - mean) * (v[i] - mean);
    variance /= static_cast<double>(n);
  }
  const double floor = 1e-6 * magnitude;
  if (n < 3 || !(variance > floor * floor)) {
    std::fill(v.begin(), v.end(), 0.0);
    std::fill(valid.begin(), valid.end(), std::uint8_t{0});
    return;
  }
  const double inverse_sd = 1.0 / std::sqrt(variance);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = valid[i] ? (v[i] - mean) * inverse_sd : 0.0;
}

}  // namespace

image_sampler::image_sampler(const geom::proj_context& proj, const geom::metric_frame& frame, const std::string& layer_crs_wkt,
                             const io::raster_source& raster, int band_or_0_for_luminance)
    : m_raster(&raster), m_geodesic(frame.geodesic()), m_aeqd(frame.geodesic()) {
  const io::raster_info& info = raster.info();
  const std::string what = "raster '" + info.path + "'";
  if (band_or_0_for_luminance < 0 || band_or_0_for_luminance > info.bands)
    throw std::invalid_argument(what + " has " + std::to_string(info.bands) + " band(s), not band " + std::to_string(band_or_0_for_luminance));
  if (band_or_0_for_luminance > 0) m_bands = {band_or_0_for_luminance};
  else if (info.bands >= 3) m_bands = {1, 2, 3};
  else m_bands = {1};

  PJ_CONTEXT* ctx = proj.get();
  geom::pj_ptr layer(proj_create(ctx, layer_crs_wkt.c_str()));
  if (!layer) throw error(status::input_invalid, "PROJ cannot read the CRS of the structures' layer");
  geom::pj_ptr geodetic(proj_crs_get_geodetic_crs(ctx, layer.get()));
  geom::pj_ptr target(proj_create(ctx, info.crs.wkt.c_str()));
  const std::string names = "its CRS '" + (target ? name_of(target.get()) : info.crs.name) + "' and the structures' CRS '" +
                            name_of(layer.get()) + "'";
  if (!geodetic || !target) throw error(status::input_invalid, what + ": PROJ cannot relate " + names);
  // A raster in an engineering CRS has no place on the Earth, whatever PROJ would make of it.
  geom::pj_ptr target_geodetic;
  if (proj_get_type(target.get()) != PJ_TYPE_ENGINEERING_CRS) target_geodetic.reset(proj_crs_get_geodetic_crs(ctx, target.get()));
  if (!target_geodetic) throw error(status::input_invalid, what + ": PROJ cannot relate " + names + " (the raster's has no geodetic datum)");
  geom::pj_ptr raw(proj_create_crs_to_crs_from_pj(ctx, geodetic.get(), target.get(), nullptr, nullptr));
  if (raw) m_to_raster.reset(proj_normalize_for_visualization(ctx, raw.get()));
  if (!m_to_raster) throw error(status::input_invalid, what + ": PROJ cannot relate " + names);
}

image_signature image_sampler::sample(const geom::structure& s, const signature& boundary, int angles, int rings) const {
  if (angles < 1 || rings < 1) throw std::invalid_argument("an image signature needs at least one angle and one ring");
  if (boundary.structure_id != s.id) throw std::invalid_argument("the boundary signature is of another structure");
  image_signature sig;
  sig.structure_id = s.id;
  sig.angles = angles;
  sig.rings = rings;
  const auto k_count = static_cast<std::size_t>(angles), r_count = static_cast<std::size_t>(rings);
  const std::size_t n = k_count * r_count;
  sig.values.assign(n, 0.0f);
  sig.valid.assign(n, 0);
  const double outer = boundary.max_radius;
  sig.outer_radius_m = outer;
  if (!(outer > 0) || !std::isfinite(outer)) return sig;
  sig.level = m_raster->level_for_step(outer / rings);

  // Local frame -> longitude/latitude (the inverse of geom::to_local) -> the raster's CRS.
  // AzimuthalEquidistant::Reverse solves one direct geodesic problem per point (about 500 us
  // for 1024 points); but the rings of one angle lie on one geodesic from the patch centre, so
  // the centre goes through Reverse and each angle is one GeodesicLine, its rings positions
  // along it (about 180 us). That is Reverse itself when the patch centre is the frame's
  // centre. boundary.centroid, the ground area centroid, lies within centimetres of it (the
  // frame's centre is the centroid in the layer's CRS); off it the two differ by about
  // |c| rho tan(lat) / a, measured 6 um per metre of offset at rho = 60 m and 34 degrees.
  std::vector<double> x(n), y(n);
  double lat_c = 0, lon_c = 0;
  {
    double azimuth = 0, scale = 0;
    m_aeqd.Reverse(s.origin_lonlat.y, s.origin_lonlat.x, boundary.centroid.x, boundary.centroid.y, lat_c, lon_c, azimuth, scale);
  }
  constexpr unsigned caps = GeographicLib::Geodesic::DISTANCE_IN | GeographicLib::Geodesic::LATITUDE | GeographicLib::Geodesic::LONGITUDE;
  for (std::size_t k = 0; k < k_count; ++k) {
    // Angle theta counter-clockwise from east is azimuth 90 - theta clockwise from north.
    const double azimuth = 90.0 - 360.0 * static_cast<double>(k) / static_cast<double>(k_count);
    const GeographicLib::GeodesicLine line = m_geodesic.Line(lat_c, lon_c, azimuth, caps);
    for (std::size_t r = 0; r < r_count; ++r) {
      const double radius = (static_cast<double>(r) + 0.5) / static_cast<double>(r_count) * outer;
      double lat = 0, lon = 0;
      line.Position(radius, lat, lon);
      x[k * r_count + r] = lon;
      y[k * r_count + r] = lat;
    }
  }
  proj_trans_generic(m_to_raster.get(), PJ_FWD, x.data(), sizeof(double), n, y.data(), sizeof(double), n, nullptr, 0, 0, nullptr, 0, 0);
  // A point PROJ could not transform comes back as HUGE_VAL: make it NaN, which the raster's
  // bounds test rejects (masked), rather than rely on an infinity staying off the raster.
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(x[i]) || !std::isfinite(y[i])) x[i] = y[i] = std::numeric_limits<double>::quiet_NaN();

  static constexpr double luminance[3] = {0.299, 0.587, 0.114};
  std::vector<double> v(n, 0.0);
  std::vector<std::uint8_t> valid(n, 1);
  for (std::size_t b = 0; b < m_bands.size(); ++b) {
    const auto read = m_raster->sample(x, y, m_bands[b], sig.level);
    const double weight = m_bands.size() == 3 ? luminance[b] : 1.0;
    for (std::size_t i = 0; i < n; ++i) {
      if (read[i]) v[i] += weight * *read[i];
      else valid[i] = 0;
    }
  }
  normalise(v, valid);
  std::size_t count = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sig.values[i] = static_cast<float>(v[i]);
    sig.valid[i] = valid[i];
    count += valid[i];
  }
  sig.coverage = static_cast<double>(count) / static_cast<double>(n);
  return sig;
}

std::optional<double> image_dissimilarity(const image_signature& a, const image_signature& b, int shift, bool mirrored) {
  if (a.angles != b.angles || a.rings != b.rings)
    throw std::invalid_argument("image signatures of different K or R cannot be compared");
  const int k_count = a.angles, r_count = a.rings;
  if (k_count < 1 || r_count < 1) return std::nullopt;
  const std::size_t expected = static_cast<std::size_t>(k_count) * static_cast<std::size_t>(r_count);
  if (a.values.size() != expected || a.valid.size() != expected || b.values.size() != expected || b.valid.size() != expected)
    throw std::invalid_argument("an image signature's values or mask do not have K x R entries");
  const int s = ((shift % k_count) + k_count) % k_count;
  // One pass of sums over the overlap: means, variances and the covariance from them.
  std::size_t n = 0;
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  for (int k = 0; k < k_count; ++k) {
    const int ka = mirrored ? (k_count - k) % k_count : k;
    const int kb = (k + s) % k_count;
    const auto ia = static_cast<std::size_t>(ka) * static_cast<std::size_t>(r_count);
    const auto ib = static_cast<std::size_t>(kb) * static_cast<std::size_t>(r_count);
    for (std::size_t r = 0; r < static_cast<std::size_t>(r_count); ++r) {
      if (!a.valid[ia + r] || !b.valid[ib + r]) continue;
      const double va = a.values[ia + r], vb = b.values[ib + r];
      ++n;
      sa += va;
      sb += vb;
      saa += va * va;
      sbb += vb * vb;
      sab += va * vb;
    }
  }
  if (n < 3) return std::nullopt;
  // The values are already unit-variance over each patch, so these sums are well scaled.
  const double count = static_cast<double>(n);
  const double ma = sa / count, mb = sb / count;
  const double va = saa / count - ma * ma, vb = sbb / count - mb * mb;
  if (!(va > 1e-12) || !(vb > 1e-12)) return std::nullopt;
  const double correlation = std::clamp((sab / count - ma * mb) / std::sqrt(va * vb), -1.0, 1.0);
  return 1.0 - correlation;
}

}  // namespace urbandict::similarity
