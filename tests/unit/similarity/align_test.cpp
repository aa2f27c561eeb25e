// The aligned dissimilarity on real parcels: a Tenerife parcel (UTM, so a rotation of its
// coordinates is a rigid motion on the ground) against itself rotated about an arbitrary point
// and translated, at angles on and between the K steps, mirrored, and scaled.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstring>
#include <span>
#include <iostream>
#include <tuple>
#include <filesystem>

#include <ogrsf_frmts.h>

#include "similarity/align.hpp"
#include "similarity/signature.hpp"
#include "support/engine_support.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

struct copy_spec {
  double angle_deg = 0;
  bool mirror = false;
  double scale = 1.0;
};

// Rotates (and mirrors, scales) g about (px, py) and moves it by (dx, dy).
void move(OGRGeometry* g, const copy_spec& c, double px, double py, double dx, double dy) {
  test::move_rings(g, c.angle_deg * M_PI / 180.0, px, py, dx, dy, c.mirror, c.scale);
}

// Writes the nth Tenerife parcel and its copies; returns the file path.
std::string write_copies(const std::string& dir, std::int64_t nth, const std::vector<copy_spec>& copies) {
  GDALDataset* src = GDALDataset::Open(test::sample_data("tenerife.gpkg").c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY);
  OGRLayer* parcels = src->GetLayerByName("parcels");
  std::unique_ptr<OGRFeature> f;
  for (std::int64_t i = 0; i <= nth; ++i) f.reset(parcels->GetNextFeature());
  EXPECT_TRUE(f) << "no parcel number " << nth;
  std::unique_ptr<OGRGeometry> original(OGRGeometryFactory::forceToPolygon(f->GetGeometryRef()->clone()));
  const std::string path = dir + "/copies_" + std::to_string(nth) + ".gpkg";
  GDALDataset* out = GetGDALDriverManager()->GetDriverByName("GPKG")->Create(path.c_str(), 0, 0, 0, GDT_Unknown, nullptr);
  OGRLayer* layer = out->CreateLayer("parcels", parcels->GetSpatialRef(), wkbPolygon, nullptr);
  OGREnvelope e;
  original->getEnvelope(&e);
  for (std::size_t i = 0; i < copies.size() + 1; ++i) {
    std::unique_ptr<OGRGeometry> g(original->clone());
    // Rotate about a point off the parcel, and move the copy away.
    if (i > 0) move(g.get(), copies[i - 1], e.MinX - 37.0, e.MaxY + 11.0, 500.0 * static_cast<double>(i), -250.0);
    OGRFeature copy(layer->GetLayerDefn());
    copy.SetGeometry(g.get());
    EXPECT_EQ(layer->CreateFeature(&copy), OGRERR_NONE);
  }
  GDALClose(out);
  GDALClose(src);
  return path;
}

struct signatures_of_copies {
  test::built_structures built;
  std::vector<similarity::signature> sigs;
  std::vector<similarity::prepared> prepared;
};

void sign(signatures_of_copies& s, const std::string& path, int k) {
  test::build_structures(s.built, {path, "parcels"}, {});
  for (const auto& st : s.built.result.structures) s.sigs.push_back(similarity::boundary_signature(st, k));
  for (const auto& sig : s.sigs) s.prepared.push_back(similarity::prepare(sig));
}

double angle_error(double a, double b) {
  const double d = std::fmod(std::abs(a - b), 360.0);
  return std::min(d, 360.0 - d);
}

class AlignRealParcels : public ::testing::TestWithParam<std::int64_t> {};

TEST_P(AlignRealParcels, RotatedCopiesAlignAtTheirAngle) {
  const std::string dir = test::scratch_dir("align");
  const std::vector<double> angles = {0.0, 1.3, 2.8125, 5.625, 17.0, 45.7, 90.0, 133.3, 200.1, 271.4, 359.2};
  std::vector<copy_spec> copies;
  for (double a : angles) copies.push_back({a, false, 1.0});
  signatures_of_copies s;
  sign(s, write_copies(dir, GetParam(), copies), 64);
  ASSERT_EQ(s.sigs.size(), angles.size() + 1);
  const double radius = s.sigs[0].mean_radius;
  similarity::compare_options options;
  for (std::size_t i = 0; i < angles.size(); ++i) {
    const auto c = similarity::compare(s.prepared[0], s.prepared[i + 1], options);
    EXPECT_LE(c.distance, 0.01 * radius) << "angle " << angles[i] << " radius " << radius;
    EXPECT_LT(angle_error(c.rotation_deg, angles[i]), 0.5) << "angle " << angles[i] << " found " << c.rotation_deg;
    EXPECT_FALSE(c.mirrored);
  }
  std::filesystem::remove_all(dir);
}

TEST_P(AlignRealParcels, MirrorImagesMatchWithMirroring) {
  const std::string dir = test::scratch_dir("mirror");
  signatures_of_copies s;
  sign(s, write_copies(dir, GetParam(), {{33.3, true, 1.0}}), 64);
  const double radius = s.sigs[0].mean_radius;
  similarity::compare_options plain, mirroring;
  mirroring.mirror = true;
  const auto without = similarity::compare(s.prepared[0], s.prepared[1], plain);
  const auto with = similarity::compare(s.prepared[0], s.prepared[1], mirroring);
  EXPECT_LE(with.distance, 0.01 * radius);
  EXPECT_LE(with.distance, without.distance);
  if (with.distance < without.distance) {
    EXPECT_TRUE(with.mirrored);
  }
  std::filesystem::remove_all(dir);
}

TEST(Align, MirrorImagesOfAsymmetricLotsMatchOnlyWithMirroring) {
  // Rectangles are their own mirror images; most real lots are not.
  const std::string dir = test::scratch_dir("mirrors");
  std::size_t asymmetric = 0, tried = 0;
  for (std::int64_t nth : {0, 17, 40, 77, 100, 150, 185}) {
    signatures_of_copies s;
    sign(s, write_copies(dir, nth, {{33.3, true, 1.0}}), 64);
    similarity::compare_options plain;
    const auto without = similarity::compare(s.prepared[0], s.prepared[1], plain);
    asymmetric += without.distance > 0.02 * s.sigs[0].mean_radius ? 1 : 0;
    ++tried;
  }
  EXPECT_GE(asymmetric, 4u) << "of " << tried;
  std::filesystem::remove_all(dir);
}

TEST_P(AlignRealParcels, ScalingByTenPercentCostsTenPercentOfTheRadius) {
  const std::string dir = test::scratch_dir("scale");
  signatures_of_copies s;
  sign(s, write_copies(dir, GetParam(), {{21.0, false, 1.1}}), 64);
  const double radius = s.sigs[0].mean_radius;
  similarity::compare_options options;
  const auto c = similarity::compare(s.prepared[0], s.prepared[1], options);
  // r -> 1.1 r: the RMS radial difference is 0.1 x the RMS radius, a little above 0.1 x the mean.
  EXPECT_GT(c.distance, 0.095 * radius);
  EXPECT_LT(c.distance, 0.13 * radius);
  std::filesystem::remove_all(dir);
}

// The nth parcel of the layer: small, large, L-shaped and irregular lots among them.
INSTANTIATE_TEST_SUITE_P(Tenerife, AlignRealParcels, ::testing::Values(0, 17, 40, 77, 100, 150, 185));

// The squared RMS distance of two prepared signatures with B turned by alpha (A mirrored when
// asked), directly from the definition on the spectra: one cos and sin per bin, no recurrence,
// no SIMD; the reference the fast kernels of align.cpp are checked against.
double reference_squared(const similarity::prepared& a, const similarity::prepared& b, bool mirrored, double alpha,
                         const similarity::compare_options& o) {
  const int n = a.sig->samples;
  // A structure without buildings keeps no building spectrum: its bins are zeros.
  auto channel = [&](std::span<const std::complex<float>> x, std::span<const std::complex<float>> z, double ex, double ez) {
    double correlation = 0;
    for (std::size_t f = 0; f < (x.empty() || z.empty() ? 0 : x.size()); ++f) {
      const double w = (f == 0 || 2 * f == static_cast<std::size_t>(n)) ? 1.0 : 2.0;
      const std::complex<double> xf(x[f]), zf(z[f]);
      const std::complex<double> xa = mirrored ? xf : std::conj(xf);
      correlation += w * (xa * zf * std::polar(1.0, static_cast<double>(f) * alpha)).real();
    }
    return std::max(0.0, (ex + ez - 2 * correlation / n) / n);
  };
  return o.parcel_weight * channel(a.parcel_spectrum, b.parcel_spectrum, a.parcel_energy, b.parcel_energy) +
         o.building_weight * channel(a.building_spectrum, b.building_spectrum, a.building_energy, b.building_energy);
}

TEST(Align, RefinedDistanceIsTheTrueDistanceAtItsAngleAndALocalMinimum) {
  // Bubenec plots with their buildings (both channels), with and without mirroring: the fast
  // kernels (SIMD recurrences, weights folded into the products, safeguarded Newton) must give
  // the distance the definition gives at the angle returned, and no angle near it may do better;
  // over the whole circle, the refined search must find the best alignment for nearly all pairs.
  signatures_of_copies s;
  test::build_structures(s.built, {test::sample_data("bubenec.gpkg"), "plots"}, {test::sample_data("bubenec.gpkg"), "buildings"});
  for (const auto& st : s.built.result.structures) s.sigs.push_back(similarity::boundary_signature(st, 64));
  for (const auto& sig : s.sigs) s.prepared.push_back(similarity::prepare(sig));
  ASSERT_GT(s.prepared.size(), 300u);
  std::size_t pairs = 0, global = 0;
  for (const bool mirror : {false, true}) {
    similarity::compare_options o;
    o.mirror = mirror;
    o.building_weight = 0.7;
    for (std::size_t i = 0; i < s.prepared.size(); i += 37)
      for (std::size_t j = 5; j < s.prepared.size(); j += 29) {
        const auto& a = s.prepared[i];
        const auto& b = s.prepared[j];
        const auto c = similarity::compare(a, b, o);
        // compare() aligns the pair in structure-id order; the reference does too.
        const bool swap = a.sig->structure_id > b.sig->structure_id;
        const auto& x = swap ? b : a;
        const auto& y = swap ? a : b;
        double alpha = c.rotation_deg * M_PI / 180.0;
        if (swap && !c.mirrored) alpha = -alpha;
        // Squares, compared to the rounding of E_a + E_b - 2 X (the energies are ~ r^2).
        const double scale = 1e-11 * (1.0 + x.sig->mean_radius * x.sig->mean_radius + y.sig->mean_radius * y.sig->mean_radius);
        ASSERT_NEAR(c.distance * c.distance, reference_squared(x, y, c.mirrored, alpha, o), scale) << i << " " << j;
        ASSERT_NEAR(c.parcel_term * c.parcel_term, reference_squared(x, y, c.mirrored, alpha, {1.0, 0.0}), scale) << i << " " << j;
        // Around the angle found (+-0.1 degree in 0.005 degree steps), nothing better: a local
        // minimum. (The distance of real lots is rough at the scale of the N rays, 0.7 degree:
        // another local minimum a degree away may be a little better, as for the golden-section
        // search this refinement replaced; the whole-circle check below bounds that.)
        for (int t = -20; t <= 20; ++t) {
          const double near = reference_squared(x, y, c.mirrored, alpha + t * 0.005 * M_PI / 180.0, o);
          ASSERT_GE(near, c.distance * c.distance - scale) << i << " " << j << " at " << t * 0.005 << " degrees off, by " << c.distance * c.distance - near << " m2, rotation " << c.rotation_deg;
        }
        // Over the whole circle: every half degree (both sides when mirroring), then every 0.01
        // degree within half a degree of the best of those.
        double best = INFINITY, best_angle = 0;
        bool best_mirrored = false;
        for (const bool m : {false, true}) {
          if (m && !mirror) break;
          for (int t = 0; t < 720; ++t) {
            const double d = reference_squared(x, y, m, t * M_PI / 360.0, o);
            if (d < best) std::tie(best, best_angle, best_mirrored) = std::make_tuple(d, t * M_PI / 360.0, m);
          }
        }
        for (int t = -50; t <= 50; ++t) best = std::min(best, reference_squared(x, y, best_mirrored, best_angle + t * M_PI / 18000.0, o));
        best = std::sqrt(best);
        ASSERT_LE(c.distance, best + 1e-3 * (1.0 + x.sig->mean_radius)) << i << " " << j << ": worse than a grid over the circle";
        global += c.distance <= best + 1e-6 * (1.0 + x.sig->mean_radius) ? 1 : 0;
        ++pairs;
      }
  }
  EXPECT_GT(pairs, 300u);
  std::cout << global << " of " << pairs << " pairs at the best alignment of the whole circle\n";
  // Measured: 294 of 308, with this refinement and with the golden-section search before it
  // (the others are pairs whose best alignment is not next to the best of the 64 band-limited
  // steps, which both refine from).
  EXPECT_GT(static_cast<double>(global), 0.93 * static_cast<double>(pairs)) << "pairs whose refined distance is the best over the whole circle";
}

TEST(Align, SymmetricNonNegativeAndBoundedBelowOnTheSampleLayers) {
  for (const auto& [path, layer] : std::vector<std::pair<std::string, std::string>>{
           {test::sample_data("tenerife.gpkg"), "parcels"}, {test::sample_data("bubenec.gpkg"), "plots"}}) {
    signatures_of_copies s;
    test::build_structures(s.built, {path, layer}, {});
    for (const auto& st : s.built.result.structures) s.sigs.push_back(similarity::boundary_signature(st, 64));
    for (const auto& sig : s.sigs) s.prepared.push_back(similarity::prepare(sig));
    similarity::compare_options options;
    options.mirror = true;
    std::size_t pairs = 0;
    for (std::size_t i = 0; i < s.prepared.size(); ++i)
      for (std::size_t j = i + 1; j < s.prepared.size(); ++j) {
        const auto ab = similarity::compare(s.prepared[i], s.prepared[j], options);
        const auto ba = similarity::compare(s.prepared[j], s.prepared[i], options);
        ASSERT_GE(ab.distance, 0.0);
        ASSERT_EQ(ab.distance, ba.distance) << i << " " << j;
        ASSERT_EQ(ab.mirrored, ba.mirrored);
        if (!ab.mirrored) {
          ASSERT_NEAR(std::fmod(ab.rotation_deg + ba.rotation_deg, 360.0), 0.0, 1e-9);
        }
        ASSERT_LE(similarity::spectral_lower_bound(s.prepared[i], s.prepared[j], options), ab.distance + 1e-9) << i << " " << j;
        ++pairs;
      }
    EXPECT_GT(pairs, 17000u) << path;  // every pair: 186 Tenerife parcels, 406 Bubenec plots
  }
}

TEST(Align, SpectraInAPoolAreTheSameAndCopiesOwnTheirs) {
  // The build keeps the parcel channels in one spectrum_pool; everything read of them must be
  // the same numbers as a structure's own spectra, and a copy of a prepared structure must point
  // into its own memory, not into the one it was copied from.
  signatures_of_copies s;
  test::build_structures(s.built, {test::sample_data("bubenec.gpkg"), "plots"}, {test::sample_data("bubenec.gpkg"), "buildings"});
  for (const auto& st : s.built.result.structures) s.sigs.push_back(similarity::boundary_signature(st, 64));
  const std::size_t n = s.sigs.size();
  ASSERT_GT(n, 300u);
  const similarity::spectrum_pool pool(n, s.sigs.front().samples);
  std::vector<similarity::prepared> owned, pooled;
  for (std::size_t i = 0; i < n; ++i) {
    owned.push_back(similarity::prepare(s.sigs[i]));
    pooled.push_back(similarity::prepare(s.sigs[i], pool.slot(i)));
  }
  auto same_floats = [](auto x, auto y) {
    return x.size() == y.size() && (x.empty() || std::memcmp(x.data(), y.data(), x.size_bytes()) == 0);
  };
  std::size_t with_buildings = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& a = owned[i];
    const auto& b = pooled[i];
    EXPECT_TRUE(same_floats(a.parcel_spectrum, b.parcel_spectrum)) << i;
    EXPECT_TRUE(same_floats(a.building_spectrum, b.building_spectrum)) << i;
    EXPECT_EQ(a.parcel_energy, b.parcel_energy) << i;
    EXPECT_EQ(a.building_energy, b.building_energy) << i;
    // The parcel channel in the pool's slot, nothing of it in the structure's own memory.
    EXPECT_EQ(reinterpret_cast<const float*>(b.parcel_spectrum.data()), pool.slot(i).data());
    EXPECT_EQ(b.owned.size(), b.building_spectrum.empty() ? 0u : 2 * b.building_spectrum.size()) << i;
    EXPECT_EQ(a.building_spectrum.empty(), a.building_energy == 0) << i;
    with_buildings += a.building_spectrum.empty() ? 0 : 1;
  }
  EXPECT_GT(with_buildings, 100u);
  similarity::compare_options o;
  o.building_weight = 0.7;
  for (std::size_t i = 0; i < n; i += 41)
    for (std::size_t j = 3; j < n; j += 53) {
      const auto x = similarity::compare(owned[i], owned[j], o), y = similarity::compare(pooled[i], pooled[j], o);
      EXPECT_EQ(x.distance, y.distance) << i << " " << j;
      EXPECT_EQ(x.rotation_deg, y.rotation_deg) << i << " " << j;
      EXPECT_EQ(similarity::spectral_lower_bound(owned[i], owned[j], o), similarity::spectral_lower_bound(pooled[i], pooled[j], o));
    }
  // A copy outlives its original: its spans point into its own floats.
  std::size_t k = 0;
  while (k < n && owned[k].building_spectrum.empty()) ++k;
  ASSERT_LT(k, n);
  const double before = similarity::compare(owned[k], owned[0], o).distance;
  similarity::prepared copy = owned[k];
  owned[k] = similarity::prepared();
  const float* own = copy.owned.data();
  EXPECT_EQ(reinterpret_cast<const float*>(copy.parcel_spectrum.data()), own);
  EXPECT_EQ(reinterpret_cast<const float*>(copy.building_spectrum.data()), own + 2 * copy.parcel_spectrum.size());
  EXPECT_EQ(similarity::compare(copy, owned[0], o).distance, before);
  // And a copy of a pooled one still reads the pool for its parcel channel.
  const similarity::prepared pooled_copy = pooled[k];
  EXPECT_EQ(reinterpret_cast<const float*>(pooled_copy.parcel_spectrum.data()), pool.slot(k).data());
  EXPECT_EQ(similarity::compare(pooled_copy, pooled[0], o).distance, before);
  // A slot of another size is refused, not overrun.
  const similarity::spectrum_pool other(1, s.sigs.front().samples / 2);
  EXPECT_THROW(similarity::prepare(s.sigs[0], other.slot(0)), std::invalid_argument);
}

}  // namespace
}  // namespace urbandict
