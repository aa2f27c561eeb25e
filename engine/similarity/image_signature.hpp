#pragma once
// Image signatures: what a raster (orthophoto, DSM, height above ground) shows around a
// structure, as a polar patch of K angles x R rings centred on the structure's area centroid
// and reaching out to its parcel's farthest boundary crossing, in ground metres of the
// structure's local frame. Angle k is at theta = 2 pi k / K counter-clockwise from east, as in
// the boundary signature, so a rotation of the structure on the ground is a circular shift of
// the patch's angles, and the image term can be searched over the same K steps as the
// geometry. Values are normalised (zero mean, unit variance over the samples that hit the
// raster), so a brighter image or a taller city does not count as a different structure.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <GeographicLib/AzimuthalEquidistant.hpp>
#include <GeographicLib/Geodesic.hpp>

#include "geom/metric_frame.hpp"
#include "geom/structures.hpp"
#include "io/raster_source.hpp"
#include "similarity/signature.hpp"

namespace urbandict::similarity {

struct image_signature {
  std::int64_t structure_id = 0;
  int angles = 0;                   // K
  int rings = 0;                    // R; ring r at radius (r + 0.5) / R x the outer radius
  std::vector<float> values;        // K*R, index k*R + r (angle-major); zero mean, unit variance over valid samples, 0 where invalid
  std::vector<std::uint8_t> valid;  // K*R, 1 where the sample is on the raster and not nodata
  int level = 0;                    // overview level read (0 = full resolution)
  double coverage = 0;              // fraction of valid samples (0 when the patch was unusable: < 3 valid or constant)
  double outer_radius_m = 0;        // the patch's outer radius: the largest parcel radius of the boundary signature
};

// Samples a raster around structures. Built once per run and raster: it holds the PROJ
// transformation from the geodetic CRS of the structures' layer (the longitude/latitude their
// local frames are placed in) to the raster's CRS, created once and never per structure.
// The proj context, frame and raster must outlive it; like them it is for one thread.
class image_sampler {
public:
  // layer_crs_wkt is the CRS of the structures' layer (that of `frame`). band is 1-based; 0
  // asks for luminance 0.299 R + 0.587 G + 0.114 B of bands 1-3 when the raster has 3 or more
  // bands, band 1 otherwise. Throws urbandict::error(status::input_invalid) naming both CRSs
  // when PROJ cannot relate them, and std::invalid_argument for a band the raster lacks.
  image_sampler(const geom::proj_context& proj, const geom::metric_frame& frame, const std::string& layer_crs_wkt,
                const io::raster_source& raster, int band_or_0_for_luminance);

  // The patch of K = angles x R = rings samples around boundary.centroid (local frame of s),
  // out to boundary.max_radius (its largest parcel ray), read at the overview level matching the ring
  // spacing, bilinear. Off-raster and nodata samples are masked (valid 0, value 0).
  image_signature sample(const geom::structure& s, const signature& boundary, int angles, int rings) const;

  // The bands read: one, or three (R, G, B) for luminance.
  const std::vector<int>& bands() const noexcept { return m_bands; }

private:
  const io::raster_source* m_raster;
  GeographicLib::Geodesic m_geodesic;
  GeographicLib::AzimuthalEquidistant m_aeqd;
  geom::pj_ptr m_to_raster;
  std::vector<int> m_bands;
};

// 1 - the normalised correlation of a's patch and b's patch rotated by `shift` angle steps
// (b's angle k + shift against a's angle k), over the samples valid in both, each renormalised
// to zero mean and unit variance over that overlap so the masks do not bias it. mirrored takes
// a's angle k as (K - k) % K (a mirrored, y -> -y, as in compare()). In [0, 2]; nothing when
// fewer than 3 samples are valid in both or either is constant over them. Throws
// std::invalid_argument when a and b differ in K or R.
std::optional<double> image_dissimilarity(const image_signature& a, const image_signature& b, int shift, bool mirrored);

}  // namespace urbandict::similarity
