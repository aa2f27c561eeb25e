#include "support/ray_check.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include <ogrsf_frmts.h>

#include "geom/geos.hpp"
#include "geom/metric_frame.hpp"
#include "similarity/signature.hpp"
#include "support/engine_support.hpp"
#include "support/test_support.hpp"
#include "support/tiled_city.hpp"

namespace urbandict::test {

// Copies of the whole Bubenec plot block, taken into UTM 33N (where a rotation is a rigid
// motion on the ground, and the grid's north is some 0.44 degrees off true north), each turned by a
// random angle about the block's centre into its own cell. With `distort` D > 0 each copy is
// first stretched by factors in [1 - D, 1 + D] along x and y and sheared by up to D / 2 about
// the centre, so no two copies of a shape are alike: a diverse city, not a city of copies.
std::string tiled_bubenec(const std::string& dir, int copies, double distort) {
  tiling t;
  t.sample = "bubenec.gpkg";
  t.layer = t.output_layer = "plots";
  t.copies = static_cast<std::size_t>(copies);
  t.epsg = 32633;
  t.gap = 200.0;
  t.distort = distort;
  t.seed = 20261220u;
  const std::string path = dir + "/tiled.gpkg";
  write_tiled_city(path, t);
  return path;
}

// Every instance of `output` (built from `city`'s plots at `eps`) checked as an independent
// checker casts its rays: on the original parcel and on the instance geometry as written, from
// the parcel's centroid, at the layer's angles (the local frame's turned by the grid
// convergence), the RMS difference over 512 rays is within the instance's error, and the error
// within eps. Returns the instances checked; `worst_excess` the largest RMS above the error.
std::size_t expect_errors_confirmed_on_rays(const std::string& city, const std::string& output, double eps, double& worst_excess) {
  built_structures built;
  build_structures(built, {city, "plots"}, {});
  std::map<std::int64_t, std::size_t> by_fid;
  for (std::size_t i = 0; i < built.result.structures.size(); ++i) by_fid[built.result.structures[i].source_fid] = i;
  const auto instances = read_layer_rows(output, "instances");
  EXPECT_EQ(instances.size(), built.result.structures.size());
  constexpr int rays = 512;
  std::size_t checked = 0;
  worst_excess = -1;
  for (const auto& inst : instances) {
    const auto fid = static_cast<std::int64_t>(inst.number.at("parcel_fid"));
    const auto& st = built.result.structures[by_fid.at(fid)];
    const double error = inst.number.at("error_m");
    EXPECT_LE(error, eps) << "parcel " << fid;
    std::vector<unsigned char> wkb(static_cast<std::size_t>(inst.geometry->WkbSize()));
    inst.geometry->exportToWkb(wkbNDR, wkb.data(), wkbVariantIso);
    const auto g = geom::from_wkb(built.geos, wkb.data(), wkb.size());
    std::vector<geom::lonlat_ring> rings;
    EXPECT_TRUE(built.frame->rings_lonlat(built.geos, g.get(), rings)) << "parcel " << fid;
    const auto placed = geom::to_local(*built.frame, rings, st.origin_lonlat.x, st.origin_lonlat.y);
    const geom::point centre = similarity::area_centroid(st.shape);
    const double layer_turn = geom::layer_axis_turn(*built.frame, st.origin_lonlat.x, st.origin_lonlat.y);
    // The grid convergence west of the zone's central meridian: 0.41 to 0.46 degrees across the copies.
    EXPECT_NEAR(layer_turn * 180 / M_PI, 0.44, 0.1);
    double sum = 0;
    for (int j = 0; j < rays; ++j) {
      const double theta = 2 * M_PI * j / rays + layer_turn;
      const double d = similarity::farthest_crossing(placed, centre, theta) - similarity::farthest_crossing(st.shape, centre, theta);
      sum += d * d;
    }
    const double rms = std::sqrt(sum / rays);
    worst_excess = std::max(worst_excess, rms - error);
    EXPECT_LE(rms, error + 0.01) << "parcel " << fid;
    ++checked;
  }
  return checked;
}

}  // namespace urbandict::test
