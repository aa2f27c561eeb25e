// Image signatures on real rasters: the Atlanta image chip under its footprints (same CRS),
// the same image and footprints rotated and mirrored together on the ground (a rotated or
// flipped geotransform over the same pixels), footprints moved half off the image, a
// three-band image built from the chip for luminance, and the Alexandria buildings
// (EPSG:4326) over a height-above-ground raster in EPSG:26918.
//
// Where the sampler should read is recomputed here by another path: local frame -> lon/lat by
// GeographicLib, then metric_frame::lonlat_to (PROJ, one transformation per call), then the
// inverse geotransform by hand; so a sampler that skipped or botched its CRS transformation,
// its angle or ring layout, or its mask would not agree with it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>

#include <GeographicLib/AzimuthalEquidistant.hpp>
#include <ogrsf_frmts.h>

#include "core/error.hpp"
#include "io/raster_source.hpp"
#include "similarity/align.hpp"
#include "similarity/image_signature.hpp"
#include "similarity/signature.hpp"
#include "support/engine_support.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

constexpr int K = 64;
constexpr int R = 16;
const double step_deg = 360.0 / K;

// A scratch directory removed when the test ends, however it ends.
struct scratch {
  explicit scratch(const std::string& hint) : path(test::scratch_dir(hint)) {}
  ~scratch() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  scratch(const scratch&) = delete;
  scratch& operator=(const scratch&) = delete;
  const std::string path;
};

// One layer of buildings (as structures) over one raster, with both kinds of signature.
struct patches {
  test::built_structures built;
  std::optional<io::raster_source> raster;
  std::optional<similarity::image_sampler> sampler;
  std::vector<similarity::signature> bounds;
  std::vector<similarity::image_signature> images;
  int rings = R;
};

void make(patches& p, const test::layer_ref& buildings, const std::string& raster_path, int rings = R, int band = 0) {
  test::build_structures(p.built, {}, buildings);
  p.rings = rings;
  p.raster.emplace(raster_path);
  p.sampler.emplace(p.built.proj, *p.built.frame, p.built.buildings->crs.wkt, *p.raster, band);
  for (const auto& s : p.built.result.structures) p.bounds.push_back(similarity::boundary_signature(s, K, 8));
  for (std::size_t i = 0; i < p.bounds.size(); ++i)
    p.images.push_back(p.sampler->sample(p.built.result.structures[i], p.bounds[i], K, rings));
}

double outer_radius(const similarity::signature& b) {
  double outer = 0;
  for (float r : b.parcel_radius) outer = std::max(outer, static_cast<double>(r));
  return outer;
}

// The sample points of structure i in the raster's CRS, index k*R + r, by the test's own path.
void expected_points(const patches& p, std::size_t i, std::vector<double>& x, std::vector<double>& y) {
  const auto& s = p.built.result.structures[i];
  const auto& b = p.bounds[i];
  const double outer = outer_radius(b);
  const GeographicLib::AzimuthalEquidistant aeqd(p.built.frame->geodesic());
  x.clear();
  y.clear();
  for (int k = 0; k < K; ++k)
    for (int r = 0; r < p.rings; ++r) {
      const double theta = 2 * M_PI * k / K, radius = (r + 0.5) / p.rings * outer;
      double lat = 0, lon = 0, azimuth = 0, scale = 0;
      aeqd.Reverse(s.origin_lonlat.y, s.origin_lonlat.x, b.centroid.x + radius * std::cos(theta), b.centroid.y + radius * std::sin(theta),
                   lat, lon, azimuth, scale);
      x.push_back(lon);
      y.push_back(lat);
    }
  ASSERT_TRUE(p.built.frame->lonlat_to(p.raster->info().crs.wkt, x, y));
}

// The patch centre (boundary.centroid) of structure i in the raster's CRS.
void centre_in_raster_crs(const patches& p, std::size_t i, double& x, double& y) {
  const auto& s = p.built.result.structures[i];
  const GeographicLib::AzimuthalEquidistant aeqd(p.built.frame->geodesic());
  double lat = 0, lon = 0, azimuth = 0, scale = 0;
  aeqd.Reverse(s.origin_lonlat.y, s.origin_lonlat.x, p.bounds[i].centroid.x, p.bounds[i].centroid.y, lat, lon, azimuth, scale);
  std::vector<double> xs = {lon}, ys = {lat};
  ASSERT_TRUE(p.built.frame->lonlat_to(p.raster->info().crs.wkt, xs, ys));
  x = xs[0];
  y = ys[0];
}

// Pixel coordinates (full resolution) of a point of the raster's CRS, inverting the
// geotransform by hand.
std::pair<double, double> pixel_of(const io::raster_info& info, double x, double y) {
  const double* gt = info.geotransform;
  const double det = gt[1] * gt[5] - gt[2] * gt[4];
  const double dx = x - gt[0], dy = y - gt[3];
  return {(gt[5] * dx - gt[2] * dy) / det, (-gt[4] * dx + gt[1] * dy) / det};
}

// 1 where the point is on the raster, at least `margin` pixels inside its edges.
std::vector<std::uint8_t> on_raster(const io::raster_info& info, const std::vector<double>& x, const std::vector<double>& y, double margin = 0) {
  std::vector<std::uint8_t> on(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    const auto [px, py] = pixel_of(info, x[i], y[i]);
    on[i] = px >= margin && py >= margin && px <= info.width - margin && py <= info.height - margin ? 1 : 0;
  }
  return on;
}

struct moments {
  std::size_t n = 0;
  double mean = 0, variance = 0;
};

moments moments_of(const similarity::image_signature& sig) {
  moments m;
  for (std::size_t i = 0; i < sig.values.size(); ++i)
    if (sig.valid[i]) {
      ++m.n;
      m.mean += sig.values[i];
    }
  if (m.n == 0) return m;
  m.mean /= static_cast<double>(m.n);
  for (std::size_t i = 0; i < sig.values.size(); ++i)
    if (sig.valid[i]) m.variance += (sig.values[i] - m.mean) * (sig.values[i] - m.mean);
  m.variance /= static_cast<double>(m.n);
  return m;
}

// Zero mean, unit variance over the valid entries (the test's own normalisation).
std::vector<double> normalised(std::vector<double> v, const std::vector<std::uint8_t>& valid) {
  double sum = 0, sq = 0, n = 0;
  for (std::size_t i = 0; i < v.size(); ++i)
    if (valid[i]) { sum += v[i]; ++n; }
  const double mean = sum / n;
  for (std::size_t i = 0; i < v.size(); ++i)
    if (valid[i]) sq += (v[i] - mean) * (v[i] - mean);
  const double sd = std::sqrt(sq / n);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = valid[i] ? (v[i] - mean) / sd : 0.0;
  return v;
}

bool fully_inside(const patches& p, std::size_t i) {
  std::vector<double> x, y;
  expected_points(p, i, x, y);
  const auto inside = on_raster(p.raster->info(), x, y, 1.0);
  return std::all_of(inside.begin(), inside.end(), [](std::uint8_t v) { return v == 1; });
}

int best_shift(const similarity::image_signature& a, const similarity::image_signature& b, bool mirrored, double* best = nullptr) {
  int arg = -1;
  double lowest = INFINITY;
  for (int s = 0; s < K; ++s) {
    const auto d = similarity::image_dissimilarity(a, b, s, mirrored);
    if (d && *d < lowest) { lowest = *d; arg = s; }
  }
  if (best != nullptr) *best = lowest;
  return arg;
}

// The Atlanta buildings moved by q -> P + M (q - P) + (dx, dy), written to a GeoPackage.
std::string write_moved_buildings(const std::string& path, const double m[4], double px, double py, double dx, double dy) {
  GDALDataset* src = GDALDataset::Open(test::sample_data("atlanta.gpkg").c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY);
  EXPECT_NE(src, nullptr);
  OGRLayer* in = src->GetLayerByName("buildings");
  GDALDataset* out = GetGDALDriverManager()->GetDriverByName("GPKG")->Create(path.c_str(), 0, 0, 0, GDT_Unknown, nullptr);
  OGRLayer* layer = out->CreateLayer("buildings", in->GetSpatialRef(), wkbPolygon, nullptr);
  in->ResetReading();
  for (std::unique_ptr<OGRFeature> f(in->GetNextFeature()); f; f.reset(in->GetNextFeature())) {
    std::unique_ptr<OGRGeometry> g(OGRGeometryFactory::forceToPolygon(f->GetGeometryRef()->clone()));
    OGRPolygon* polygon = g->toPolygon();
    for (int r = 0; r < polygon->getNumInteriorRings() + 1; ++r) {
      OGRLinearRing* ring = r == 0 ? polygon->getExteriorRing() : polygon->getInteriorRing(r - 1);
      for (int i = 0; i < ring->getNumPoints(); ++i) {
        const double x = ring->getX(i) - px, y = ring->getY(i) - py;
        ring->setPoint(i, px + m[0] * x + m[1] * y + dx, py + m[2] * x + m[3] * y + dy);
      }
    }
    OGRFeature copy(layer->GetLayerDefn());
    copy.SetGeometry(g.get());
    EXPECT_EQ(layer->CreateFeature(&copy), OGRERR_NONE);
  }
  GDALClose(out);
  GDALClose(src);
  return path;
}

// A VRT of atlanta.tif whose geotransform is the original's moved by q -> P + M (q - P): the
// same pixels, rotated (or flipped) on the ground about P.
std::string write_moved_image(const std::string& path, const double m[4], double px, double py) {
  GDALDataset* src = GDALDataset::Open(test::sample_data("atlanta.tif").c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY);
  EXPECT_NE(src, nullptr);
  double gt[6];
  EXPECT_EQ(src->GetGeoTransform(gt), CE_None);
  GDALDataset* vrt = GetGDALDriverManager()->GetDriverByName("VRT")->CreateCopy(path.c_str(), src, FALSE, nullptr, nullptr, nullptr);
  EXPECT_NE(vrt, nullptr);
  double moved[6];
  moved[0] = px + m[0] * (gt[0] - px) + m[1] * (gt[3] - py);
  moved[3] = py + m[2] * (gt[0] - px) + m[3] * (gt[3] - py);
  moved[1] = m[0] * gt[1] + m[1] * gt[4];
  moved[2] = m[0] * gt[2] + m[1] * gt[5];
  moved[4] = m[2] * gt[1] + m[3] * gt[4];
  moved[5] = m[2] * gt[2] + m[3] * gt[5];
  EXPECT_EQ(vrt->SetGeoTransform(moved), CE_None);
  GDALClose(vrt);
  GDALClose(src);
  return path;
}

// Centre of the Atlanta chip, the pivot of the moves.
constexpr double atlanta_cx = 733826.0, atlanta_cy = 3724914.0;

TEST(ImageSignature, AtlantaPatchesInsideTheImageAreFullAndNormalised) {
  patches p;
  make(p, {test::sample_data("atlanta.gpkg"), "buildings"}, test::sample_data("atlanta.tif"));
  ASSERT_EQ(p.images.size(), 43u);
  std::size_t inside = 0, partial = 0;
  for (std::size_t i = 0; i < p.images.size(); ++i) {
    const auto& sig = p.images[i];
    ASSERT_EQ(sig.structure_id, p.built.result.structures[i].id);
    ASSERT_EQ(sig.values.size(), static_cast<std::size_t>(K * R));
    ASSERT_EQ(sig.valid.size(), static_cast<std::size_t>(K * R));
    EXPECT_NEAR(sig.outer_radius_m, outer_radius(p.bounds[i]), 1e-9);
    // The image has no nodata pixel (its minimum is 54): every sample on it is valid, and
    // every sample off it masked, exactly.
    std::vector<double> x, y;
    expected_points(p, i, x, y);
    const auto on = on_raster(p.raster->info(), x, y);
    EXPECT_EQ(sig.valid, on) << "structure " << sig.structure_id;
    for (std::size_t j = 0; j < sig.values.size(); ++j)
      if (!sig.valid[j]) { EXPECT_EQ(sig.values[j], 0.0f); }
    const moments m = moments_of(sig);
    EXPECT_NEAR(m.mean, 0.0, 1e-5) << sig.structure_id;
    EXPECT_NEAR(m.variance, 1.0, 1e-4) << sig.structure_id;
    if (fully_inside(p, i)) {
      ++inside;
      EXPECT_EQ(sig.coverage, 1.0) << sig.structure_id;
    } else if (sig.coverage < 1.0) {
      ++partial;  // the footprints clipped at the image edge: their patches reach past it
      EXPECT_GT(sig.coverage, 0.0);
    }
  }
  EXPECT_GE(inside, 25u);
  EXPECT_GE(partial, 3u);
}

TEST(ImageSignature, ValuesAreTheRasterAtTheSamplePointsNormalised) {
  // Through the test's own path (metric_frame::lonlat_to, full-resolution reads at the
  // level the sampler chose) the normalised values are the same numbers.
  patches p;
  make(p, {test::sample_data("atlanta.gpkg"), "buildings"}, test::sample_data("atlanta.tif"));
  for (std::size_t i = 0; i < p.images.size(); i += 5) {
    const auto& sig = p.images[i];
    std::vector<double> x, y;
    expected_points(p, i, x, y);
    const auto read = p.raster->sample(x, y, 1, sig.level);
    std::vector<double> v(read.size());
    std::vector<std::uint8_t> valid(read.size());
    for (std::size_t j = 0; j < read.size(); ++j) {
      valid[j] = read[j] ? 1 : 0;
      v[j] = read[j] ? *read[j] : 0.0;
    }
    ASSERT_EQ(valid, sig.valid);
    const auto want = normalised(v, valid);
    for (std::size_t j = 0; j < v.size(); ++j) ASSERT_NEAR(sig.values[j], want[j], 1e-4) << sig.structure_id << " sample " << j;
  }
  // The patch is centred on boundary.centroid, not on the frame's centre (they lie within
  // centimetres of each other on real structures): moved 6 m off it, the patch moves with it.
  for (std::size_t i = 0; i < p.images.size(); ++i) {
    if (!fully_inside(p, i)) continue;
    const similarity::signature original = p.bounds[i];
    p.bounds[i].centroid.x += 5.0;
    p.bounds[i].centroid.y -= 3.0;
    const auto moved = p.sampler->sample(p.built.result.structures[i], p.bounds[i], K, R);
    std::vector<double> x, y;
    expected_points(p, i, x, y);
    const auto read = p.raster->sample(x, y, 1, moved.level);
    std::vector<double> v(read.size());
    std::vector<std::uint8_t> valid(read.size());
    for (std::size_t j = 0; j < read.size(); ++j) {
      valid[j] = read[j] ? 1 : 0;
      v[j] = read[j] ? *read[j] : 0.0;
    }
    ASSERT_EQ(valid, moved.valid);
    const auto want = normalised(v, valid);
    for (std::size_t j = 0; j < v.size(); ++j) ASSERT_NEAR(moved.values[j], want[j], 1e-4) << moved.structure_id << " sample " << j;
    const auto d = similarity::image_dissimilarity(moved, p.images[i], 0, false);
    ASSERT_TRUE(d);
    EXPECT_GT(*d, 0.1);  // and it is another patch
    p.bounds[i] = original;
    break;
  }
}

TEST(ImageSignature, SelfTermIsZeroAndAQuarterTurnCostsMore) {
  patches p;
  make(p, {test::sample_data("atlanta.gpkg"), "buildings"}, test::sample_data("atlanta.tif"));
  std::size_t checked = 0;
  for (std::size_t i = 0; i < p.images.size(); ++i) {
    if (!fully_inside(p, i)) continue;
    const auto& a = p.images[i];
    const auto self = similarity::image_dissimilarity(a, a, 0, false);
    const auto quarter = similarity::image_dissimilarity(a, a, K / 4, false);
    ASSERT_TRUE(self && quarter);
    EXPECT_NEAR(*self, 0.0, 1e-6) << a.structure_id;
    EXPECT_GT(*quarter, *self + 0.1) << a.structure_id;
    ++checked;
  }
  EXPECT_GE(checked, 25u);
  // d(a, b, s) = d(b, a, -s): the same samples paired the other way round.
  for (std::size_t i = 0; i + 1 < p.images.size(); i += 3)
    for (int s : {0, 5, 17, 40}) {
      const auto ab = similarity::image_dissimilarity(p.images[i], p.images[i + 1], s, false);
      const auto ba = similarity::image_dissimilarity(p.images[i + 1], p.images[i], -s, false);
      ASSERT_TRUE(ab && ba);
      EXPECT_NEAR(*ab, *ba, 1e-9);
      EXPECT_GE(*ab, 0.0);
      EXPECT_LE(*ab, 2.0);
    }
  // Renormalised over the overlap: half of a patch masked, and what is left scaled and offset
  // (as another sensor or another normalisation would), is still a perfect match.
  for (std::size_t i = 0; i < p.images.size(); ++i) {
    if (!fully_inside(p, i)) continue;
    similarity::image_signature half = p.images[i];
    for (std::size_t j = 0; j < half.values.size(); ++j) {
      const int k = static_cast<int>(j) / R;
      if (k < K / 4 || k >= 3 * K / 4) {
        half.valid[j] = 0;
        half.values[j] = 0;
      } else {
        half.values[j] = 0.4f * half.values[j] - 1.0f;
      }
    }
    const auto d = similarity::image_dissimilarity(p.images[i], half, 0, false);
    ASSERT_TRUE(d);
    EXPECT_NEAR(*d, 0.0, 1e-5) << p.images[i].structure_id;
    break;
  }
  // Nothing to compare: no sample valid in both.
  similarity::image_signature empty = p.images[0];
  std::fill(empty.valid.begin(), empty.valid.end(), std::uint8_t{0});
  EXPECT_FALSE(similarity::image_dissimilarity(p.images[0], empty, 0, false));
  similarity::image_signature other_k;
  other_k.angles = 32;
  other_k.rings = R;
  EXPECT_THROW(similarity::image_dissimilarity(p.images[0], other_k, 0, false), std::invalid_argument);
}

TEST(ImageSignature, OverviewLevelFollowsTheRingSpacing) {
  // Levels are read where the ring spacing outer / R reaches an overview's pixel: with R = 16
  // the Atlanta footprints (radii 3.7-17 m) mostly read the 0.5 m image, the largest (17.1 m,
  // spacing 1.07 m) the 1 m overview; with R = 4 they spread over the 1, 2 and 4 m overviews.
  for (const int rings : {R, 4}) {
    patches p;
    make(p, {test::sample_data("atlanta.gpkg"), "buildings"}, test::sample_data("atlanta.tif"), rings);
    std::size_t smallest = 0, largest = 0;
    for (std::size_t i = 0; i < p.images.size(); ++i) {
      EXPECT_EQ(p.images[i].level, p.raster->level_for_step(outer_radius(p.bounds[i]) / rings));
      if (outer_radius(p.bounds[i]) < outer_radius(p.bounds[smallest])) smallest = i;
      if (outer_radius(p.bounds[i]) > outer_radius(p.bounds[largest])) largest = i;
    }
    EXPECT_EQ(p.images[smallest].level, 0) << "R " << rings << ", radius " << outer_radius(p.bounds[smallest]) << " m";
    EXPECT_GT(p.images[largest].level, p.images[smallest].level) << "R " << rings << ", radius " << outer_radius(p.bounds[largest]) << " m";
    // Levels never decrease with the radius.
    for (std::size_t i = 0; i < p.images.size(); ++i)
      for (std::size_t j = 0; j < p.images.size(); ++j)
        if (outer_radius(p.bounds[i]) < outer_radius(p.bounds[j])) { EXPECT_LE(p.images[i].level, p.images[j].level); }
    // A coarser read is still a normalised patch (this one reaches past the chip's edge).
    const moments m = moments_of(p.images[largest]);
    EXPECT_GT(p.images[largest].coverage, 0.5);
    EXPECT_NEAR(m.mean, 0.0, 1e-5);
    EXPECT_NEAR(m.variance, 1.0, 1e-4);
    if (rings == 4) { EXPECT_GE(p.images[largest].level, 2); }
  }
}

TEST(ImageSignature, RotatedImageAndFootprintsShiftThePatchByTheAngle) {
  // The chip and its footprints rotated together by 30 degrees about a point: each patch is
  // the original's shifted by 30 / 5.625 = 5.33 angle steps, so the best shift is 5, and the
  // geometry's own alignment of the same pair says the same within one step.
  const scratch guard("image-rotated");
  const std::string& dir = guard.path;
  const double theta = 30.0 * M_PI / 180.0;
  const double m[4] = {std::cos(theta), -std::sin(theta), std::sin(theta), std::cos(theta)};
  const double pivot_x = atlanta_cx + 61.0, pivot_y = atlanta_cy - 23.0;
  patches original, rotated;
  make(original, {test::sample_data("atlanta.gpkg"), "buildings"}, test::sample_data("atlanta.tif"));
  make(rotated, {write_moved_buildings(dir + "/rotated.gpkg", m, pivot_x, pivot_y, 0, 0), "buildings"},
       write_moved_image(dir + "/rotated.vrt", m, pivot_x, pivot_y));
  // raster_source reads the rotated geotransform (GDALInvGeoTransform handles its terms).
  EXPECT_NEAR(rotated.raster->info().geotransform[2], 0.5 * std::sin(theta), 1e-12);
  ASSERT_TRUE(rotated.raster->info().pixel_size_m);
  EXPECT_NEAR(*rotated.raster->info().pixel_size_m, *original.raster->info().pixel_size_m, 1e-3);
  ASSERT_EQ(original.images.size(), rotated.images.size());
  const int expected = static_cast<int>(std::lround(30.0 / step_deg));
  ASSERT_EQ(expected, 5);
  std::size_t checked = 0;
  for (std::size_t i = 0; i < original.images.size(); ++i) {
    if (!fully_inside(original, i)) continue;
    const auto& a = original.images[i];
    const auto& b = rotated.images[i];
    EXPECT_EQ(b.coverage, 1.0) << a.structure_id;
    double lowest = 0;
    const int shift = best_shift(a, b, false, &lowest);
    EXPECT_EQ(shift, expected) << "structure " << a.structure_id;
    EXPECT_LT(lowest, 0.15) << a.structure_id;  // a third of a step (<= 0.33 m at the rim) apart
    const auto unshifted = similarity::image_dissimilarity(a, b, 0, false);
    ASSERT_TRUE(unshifted);
    EXPECT_GT(*unshifted, lowest) << a.structure_id;
    ++checked;
    // The geometry of the same pair turns A onto B by 30 degrees too, within one step of the
    // image's shift.
    const auto pa = similarity::prepare(original.bounds[i]);
    const auto pb = similarity::prepare(rotated.bounds[i]);
    const auto c = similarity::compare(pa, pb, similarity::compare_options{});
    EXPECT_NEAR(c.rotation_deg, 30.0, 0.5) << a.structure_id;
    EXPECT_LE(std::abs(c.rotation_deg - shift * step_deg), step_deg) << a.structure_id << " geometry " << c.rotation_deg << " deg";
  }
  EXPECT_GE(checked, 25u);

}

TEST(ImageSignature, MirroredImageAndFootprintsMatchOnlyMirrored) {
  // The chip and footprints flipped (grid y -> -y) and turned about a point. On the ground
  // that flips about grid east, which is -alpha from true east (alpha: the azimuth of grid
  // north, the meridian convergence), then turns by phi; a's angle -k then lies on b's
  // angle phi - 2 alpha + k. phi is chosen to make that exactly 5 steps.
  const scratch guard("image-mirrored");
  const std::string& dir = guard.path;
  patches original;
  make(original, {test::sample_data("atlanta.gpkg"), "buildings"}, test::sample_data("atlanta.tif"));
  const double pivot_x = atlanta_cx - 40.0, pivot_y = atlanta_cy + 17.0;
  const geom::point p0 = original.built.frame->to_lonlat(pivot_x, pivot_y), p1 = original.built.frame->to_lonlat(pivot_x, pivot_y + 100.0);
  double s12 = 0, alpha = 0, azi2 = 0;
  original.built.frame->geodesic().Inverse(p0.y, p0.x, p1.y, p1.x, s12, alpha, azi2);
  EXPECT_GT(std::abs(alpha), 0.5);  // about 1.4 degrees here, 2.5 degrees east of the zone's meridian
  const double phi = (2 * alpha + 5 * step_deg) * M_PI / 180.0;
  const double c = std::cos(phi), s = std::sin(phi);
  const double m[4] = {c, s, s, -c};  // R(phi) diag(1, -1)
  patches mirrored;
  make(mirrored, {write_moved_buildings(dir + "/mirrored.gpkg", m, pivot_x, pivot_y, 0, 0), "buildings"},
       write_moved_image(dir + "/mirrored.vrt", m, pivot_x, pivot_y));
  std::size_t checked = 0;
  for (std::size_t i = 0; i < original.images.size(); ++i) {
    if (!fully_inside(original, i)) continue;
    const auto& a = original.images[i];
    const auto& b = mirrored.images[i];
    EXPECT_EQ(b.coverage, 1.0);
    double with = 0, without = 0;
    EXPECT_EQ(best_shift(a, b, true, &with), 5) << a.structure_id;
    best_shift(a, b, false, &without);
    EXPECT_LT(with, 0.05) << a.structure_id;
    EXPECT_LT(with, without) << a.structure_id;
    ++checked;
  }
  EXPECT_GE(checked, 25u);
}

TEST(ImageSignature, FootprintsStraddlingTheImageEdgeAreMaskedExactlyOffIt) {
  // Every footprint moved west so that one from inside the chip has its centroid on the
  // chip's west edge: its patch is half off. The others land on, across or off the edge.
  patches original;
  make(original, {test::sample_data("atlanta.gpkg"), "buildings"}, test::sample_data("atlanta.tif"));
  std::size_t chosen = 0;
  while (chosen < original.images.size() && !fully_inside(original, chosen)) ++chosen;
  ASSERT_LT(chosen, original.images.size());
  double cx = 0, cy = 0;
  centre_in_raster_crs(original, chosen, cx, cy);
  const double west_edge = original.raster->info().geotransform[0];
  const scratch guard("image-straddle");
  const std::string& dir = guard.path;
  const double identity[4] = {1, 0, 0, 1};
  patches p;
  make(p, {write_moved_buildings(dir + "/moved.gpkg", identity, 0, 0, west_edge - cx, 0), "buildings"}, test::sample_data("atlanta.tif"));
  ASSERT_EQ(p.images.size(), original.images.size());
  std::size_t partial = 0, off = 0;
  for (std::size_t i = 0; i < p.images.size(); ++i) {
    const auto& sig = p.images[i];
    std::vector<double> x, y;
    expected_points(p, i, x, y);
    const auto on = on_raster(p.raster->info(), x, y);
    std::size_t on_count = 0;
    for (auto v : on) on_count += v;
    // Fewer than 3 samples on the raster make the whole patch unusable (all masked).
    if (on_count >= 3) {
      EXPECT_EQ(sig.valid, on) << "structure " << sig.structure_id;
      EXPECT_NEAR(sig.coverage, static_cast<double>(on_count) / (K * R), 1e-12);
      const moments m = moments_of(sig);
      EXPECT_NEAR(m.mean, 0.0, 1e-5);
      EXPECT_NEAR(m.variance, 1.0, 1e-4);
    } else {
      EXPECT_EQ(sig.coverage, 0.0);
    }
    for (std::size_t j = 0; j < sig.values.size(); ++j)
      if (!sig.valid[j]) { EXPECT_EQ(sig.values[j], 0.0f); }
    partial += sig.coverage > 0 && sig.coverage < 1 ? 1 : 0;
    off += on_count == 0 ? 1 : 0;
  }
  // The chosen one: half of it off, the western half (the rays at pi), the eastern on.
  const auto& half = p.images[chosen];
  EXPECT_GT(half.coverage, 0.4);
  EXPECT_LT(half.coverage, 0.6);
  for (int r = 0; r < R; ++r) {
    EXPECT_EQ(half.valid[static_cast<std::size_t>(K / 2 * R + r)], 0) << "ring " << r;
    EXPECT_EQ(half.valid[static_cast<std::size_t>(r)], 1) << "ring " << r;
  }
  EXPECT_GE(partial, 3u);
  EXPECT_GE(off, 3u);
}

TEST(ImageSignature, TooFewOrConstantSamplesLeaveNothingValid) {
  // Two samples on the raster: a footprint moved west until only the two easternmost samples
  // of its patch remain on the chip. And a constant raster (the chip times 0 plus 100).
  patches original;
  make(original, {test::sample_data("atlanta.gpkg"), "buildings"}, test::sample_data("atlanta.tif"));
  std::size_t chosen = 0;
  while (chosen < original.images.size() && !fully_inside(original, chosen)) ++chosen;
  ASSERT_LT(chosen, original.images.size());
  std::vector<double> x, y;
  expected_points(original, chosen, x, y);
  std::sort(x.begin(), x.end(), std::greater<>());
  const double west_edge = original.raster->info().geotransform[0];
  const scratch guard("image-few");
  const std::string& dir = guard.path;
  const double identity[4] = {1, 0, 0, 1};
  patches p;
  make(p, {write_moved_buildings(dir + "/moved.gpkg", identity, 0, 0, west_edge - 0.5 * (x[1] + x[2]), 0), "buildings"},
       test::sample_data("atlanta.tif"));
  std::vector<double> mx, my;
  expected_points(p, chosen, mx, my);
  const auto on = on_raster(p.raster->info(), mx, my);
  ASSERT_EQ(std::count(on.begin(), on.end(), 1), 2) << "gap " << x[1] - x[2] << " m";
  EXPECT_EQ(p.images[chosen].coverage, 0.0);
  EXPECT_EQ(std::count(p.images[chosen].valid.begin(), p.images[chosen].valid.end(), 1), 0);
  EXPECT_EQ(std::count(p.images[chosen].values.begin(), p.images[chosen].values.end(), 0.0f), K * R);

  const std::string vrt = dir + "/constant.vrt";
  {
    std::ofstream out(vrt);
    out << "<VRTDataset rasterXSize=\"900\" rasterYSize=\"900\">\n"
        << "  <SRS>EPSG:32616</SRS>\n  <GeoTransform>733601, 0.5, 0, 3725139, 0, -0.5</GeoTransform>\n"
        << "  <VRTRasterBand dataType=\"Float32\" band=\"1\"><ComplexSource><SourceFilename relativeToVRT=\"0\">"
        << test::sample_data("atlanta.tif") << "</SourceFilename><SourceBand>1</SourceBand>"
        << "<ScaleOffset>100</ScaleOffset><ScaleRatio>0</ScaleRatio></ComplexSource></VRTRasterBand>\n</VRTDataset>\n";
  }
  patches flat;
  make(flat, {test::sample_data("atlanta.gpkg"), "buildings"}, vrt);
  ASSERT_TRUE(flat.raster->sample({733826.0}, {3724914.0}, 1, 0)[0]);
  EXPECT_NEAR(*flat.raster->sample({733826.0}, {3724914.0}, 1, 0)[0], 100.0, 1e-9);
  for (const auto& sig : flat.images) {
    EXPECT_EQ(sig.coverage, 0.0) << sig.structure_id;
    EXPECT_EQ(std::count(sig.valid.begin(), sig.valid.end(), 1), 0);
    EXPECT_FALSE(similarity::image_dissimilarity(sig, sig, 0, false));
  }
}

TEST(ImageSignature, LuminanceOfThreeBandsAndAChosenBand) {
  // Three bands of different content: the chip, the chip 40 pixels to the west, and 80 pixels
  // to the north (each filled with nodata 0 where it runs out). Band 0 asks for luminance.
  const scratch guard("image-rgb");
  const std::string& dir = guard.path;
  const std::string vrt = dir + "/rgb.vrt";
  {
    std::ofstream out(vrt);
    out << "<VRTDataset rasterXSize=\"900\" rasterYSize=\"900\">\n"
        << "  <SRS>EPSG:32616</SRS>\n  <GeoTransform>733601, 0.5, 0, 3725139, 0, -0.5</GeoTransform>\n";
    const int offsets[3][2] = {{0, 0}, {40, 0}, {0, 80}};
    for (int b = 0; b < 3; ++b) {
      const int ox = offsets[b][0], oy = offsets[b][1];
      out << "  <VRTRasterBand dataType=\"UInt16\" band=\"" << b + 1 << "\">\n    <NoDataValue>0</NoDataValue>\n"
          << "    <SimpleSource>\n      <SourceFilename relativeToVRT=\"0\">" << test::sample_data("atlanta.tif") << "</SourceFilename>\n"
          << "      <SourceBand>1</SourceBand>\n"
          << "      <SrcRect xOff=\"" << ox << "\" yOff=\"" << oy << "\" xSize=\"" << 900 - ox << "\" ySize=\"" << 900 - oy << "\"/>\n"
          << "      <DstRect xOff=\"0\" yOff=\"0\" xSize=\"" << 900 - ox << "\" ySize=\"" << 900 - oy << "\"/>\n"
          << "    </SimpleSource>\n  </VRTRasterBand>\n";
    }
    out << "</VRTDataset>\n";
  }
  patches lum, green;
  make(lum, {test::sample_data("atlanta.gpkg"), "buildings"}, vrt);
  make(green, {test::sample_data("atlanta.gpkg"), "buildings"}, vrt, R, 2);
  ASSERT_EQ(lum.raster->info().bands, 3);
  EXPECT_EQ(lum.sampler->bands(), (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(green.sampler->bands(), (std::vector<int>{2}));
  std::size_t partial = 0;
  for (std::size_t i = 0; i < lum.images.size(); ++i) {
    std::vector<double> x, y;
    expected_points(lum, i, x, y);
    const int level = lum.images[i].level;
    const auto r = lum.raster->sample(x, y, 1, level), g = lum.raster->sample(x, y, 2, level), b = lum.raster->sample(x, y, 3, level);
    std::vector<double> v(x.size()), gv(x.size());
    std::vector<std::uint8_t> valid(x.size()), gvalid(x.size());
    for (std::size_t j = 0; j < x.size(); ++j) {
      valid[j] = r[j] && g[j] && b[j] ? 1 : 0;
      if (valid[j]) v[j] = 0.299 * *r[j] + 0.587 * *g[j] + 0.114 * *b[j];
      gvalid[j] = g[j] ? 1 : 0;
      if (gvalid[j]) gv[j] = *g[j];
    }
    ASSERT_EQ(lum.images[i].valid, valid) << lum.images[i].structure_id;
    ASSERT_EQ(green.images[i].valid, gvalid) << green.images[i].structure_id;
    partial += lum.images[i].coverage < green.images[i].coverage ? 1 : 0;
    const auto want = normalised(v, valid), gwant = normalised(gv, gvalid);
    for (std::size_t j = 0; j < v.size(); ++j) {
      ASSERT_NEAR(lum.images[i].values[j], want[j], 1e-4) << lum.images[i].structure_id;
      ASSERT_NEAR(green.images[i].values[j], gwant[j], 1e-4) << green.images[i].structure_id;
    }
  }
  EXPECT_GE(partial, 1u);  // a patch that loses samples only where band 3 runs out
  EXPECT_THROW(similarity::image_sampler(lum.built.proj, *lum.built.frame, lum.built.buildings->crs.wkt, *lum.raster, 4),
               std::invalid_argument);
}

TEST(ImageSignature, RasterInAnotherCrsIsSampledThroughTheTransformation) {
  // EPSG:4326 footprints over an EPSG:26918 height-above-ground raster. Their longitudes and
  // latitudes read as UTM metres land ~4300 km off the raster; through the sampler's
  // transformation the patches cover it, read the same numbers as the test's own path, and
  // agree with the patches of the same buildings stored in the raster's own CRS
  // (tests/data/alexandria_buildings_26918.gpkg, a different path: no datum change there).
  patches p, utm;
  make(p, {test::sample_data("alexandria.gpkg"), "buildings"}, test::sample_data("alexandria_hag.tif"));
  make(utm, {test::test_data("alexandria_buildings_26918.gpkg"), "buildings"}, test::sample_data("alexandria_hag.tif"));
  ASSERT_EQ(p.images.size(), 84u);
  ASSERT_EQ(utm.images.size(), 84u);
  EXPECT_EQ(p.built.buildings->crs.authority, "EPSG:4326");
  EXPECT_EQ(p.raster->info().crs.authority, "EPSG:26918");
  std::size_t covered = 0;
  for (std::size_t i = 0; i < p.images.size(); ++i) {
    const auto& sig = p.images[i];
    covered += sig.coverage > 0.9 ? 1 : 0;
    EXPECT_NEAR(sig.coverage, utm.images[i].coverage, 0.01) << sig.structure_id;
    const auto d = similarity::image_dissimilarity(sig, utm.images[i], 0, false);
    ASSERT_TRUE(d);
    EXPECT_LT(*d, 0.01) << sig.structure_id;
    // ... and against the patch a quarter turn round, they differ plainly.
    const auto turned = similarity::image_dissimilarity(sig, utm.images[i], K / 4, false);
    ASSERT_TRUE(turned);
    EXPECT_GT(*turned, *d) << sig.structure_id;
  }
  EXPECT_GE(covered, 76u) << "of 84";  // 90 %
  // Untransformed, the sample points are nowhere on the raster.
  {
    const auto& s = p.built.result.structures[0];
    const auto read = p.raster->sample({s.origin_lonlat.x}, {s.origin_lonlat.y}, 1, 0);
    EXPECT_FALSE(read[0]);
  }
  // The same numbers by the test's own path (nodata -9999 masked the same way).
  for (std::size_t i = 0; i < p.images.size(); i += 7) {
    std::vector<double> x, y;
    expected_points(p, i, x, y);
    const auto read = p.raster->sample(x, y, 1, p.images[i].level);
    std::vector<double> v(read.size());
    std::vector<std::uint8_t> valid(read.size());
    for (std::size_t j = 0; j < read.size(); ++j) {
      valid[j] = read[j] ? 1 : 0;
      v[j] = read[j] ? *read[j] : 0.0;
    }
    ASSERT_EQ(valid, p.images[i].valid);
    const auto want = normalised(v, valid);
    for (std::size_t j = 0; j < v.size(); ++j) ASSERT_NEAR(p.images[i].values[j], want[j], 1e-4);
  }
}

TEST(ImageSignature, RasterWithNoPlaceOnEarthIsAClearError) {
  const scratch guard("image-local");
  const std::string& dir = guard.path;
  const std::string vrt = dir + "/local.vrt";
  {
    std::ofstream out(vrt);
    out << "<VRTDataset rasterXSize=\"900\" rasterYSize=\"900\">\n"
        << "  <SRS>LOCAL_CS[\"site grid\",UNIT[\"metre\",1],AXIS[\"Easting\",EAST],AXIS[\"Northing\",NORTH]]</SRS>\n"
        << "  <GeoTransform>0, 0.5, 0, 450, 0, -0.5</GeoTransform>\n"
        << "  <VRTRasterBand dataType=\"UInt16\" band=\"1\"><SimpleSource><SourceFilename relativeToVRT=\"0\">"
        << test::sample_data("atlanta.tif") << "</SourceFilename><SourceBand>1</SourceBand></SimpleSource></VRTRasterBand>\n"
        << "</VRTDataset>\n";
  }
  test::built_structures built;
  test::build_structures(built, {}, {test::sample_data("atlanta.gpkg"), "buildings"});
  io::raster_source raster(vrt);
  try {
    similarity::image_sampler sampler(built.proj, *built.frame, built.buildings->crs.wkt, raster, 0);
    ADD_FAILURE() << "no error";
  } catch (const error& e) {
    EXPECT_EQ(e.code(), status::input_invalid);
    const std::string what = e.what();
    EXPECT_NE(what.find("site grid"), std::string::npos) << what;
    EXPECT_NE(what.find("WGS 84 / UTM zone 16N"), std::string::npos) << what;
  }
}

// A sampler holds one PROJ transformation and reads through GDAL's block cache: a structure
// sampled again, after all the others, gives the same patch to the bit. (Its time per patch is
// BM_ImageSignaturePerStructure in tests/bench/compare_bench.cpp.)
TEST(ImageSignature, SamplingAgainGivesTheSamePatch) {
  patches p;
  make(p, {test::sample_data("atlanta.gpkg"), "buildings"}, test::sample_data("atlanta.tif"));
  ASSERT_FALSE(p.images.empty());
  double coverage = 0;
  for (std::size_t i = p.images.size(); i-- > 0;) {
    const auto again = p.sampler->sample(p.built.result.structures[i], p.bounds[i], K, R);
    EXPECT_EQ(again.values, p.images[i].values) << "structure " << i;
    EXPECT_EQ(again.valid, p.images[i].valid) << "structure " << i;
    EXPECT_EQ(again.level, p.images[i].level) << "structure " << i;
    EXPECT_EQ(again.coverage, p.images[i].coverage) << "structure " << i;
    coverage += again.coverage;
  }
  EXPECT_GT(coverage, 0) << "the Atlanta footprints lie on the Atlanta image";
}

}  // namespace
}  // namespace urbandict
