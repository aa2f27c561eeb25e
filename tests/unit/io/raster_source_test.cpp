// Rasters in their own CRS: facts, overview choice, and windowed bilinear sampling with nodata
// and off-raster points masked.
#include <gtest/gtest.h>

#include "core/error.hpp"
#include "io/raster_source.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

TEST(RasterSource, AtlantaImageFacts) {
  io::raster_source r(test::sample_data("atlanta.tif"));
  const auto& info = r.info();
  EXPECT_EQ(info.width, 900);
  EXPECT_EQ(info.height, 900);
  EXPECT_EQ(info.bands, 1);
  EXPECT_EQ(info.crs.authority, "EPSG:32616");
  ASSERT_TRUE(info.pixel_size_m);
  EXPECT_NEAR(*info.pixel_size_m, 0.5, 0.01);  // 0.5 m UTM pixels, UTM scale ~0.9997 there
  ASSERT_EQ(info.overviews.size(), 3u);
  EXPECT_EQ(info.overviews[0].width, 450);
  EXPECT_EQ(r.level_for_step(0.4), 0);
  EXPECT_EQ(r.level_for_step(1.1), 1);
  EXPECT_EQ(r.level_for_step(2.5), 2);
  EXPECT_EQ(r.level_for_step(100), 3);
}

TEST(RasterSource, SamplesBilinearAndMasksOffRaster) {
  io::raster_source r(test::sample_data("alexandria_hag.tif"));
  const auto& gt = r.info().geotransform;
  ASSERT_TRUE(r.info().nodata);
  // Pixel centres give the pixel values; the midpoint of two centres their mean.
  const double x0 = gt[0] + 100.5 * gt[1], y0 = gt[3] + 100.5 * gt[5];
  const auto centres = r.sample({x0, x0 + gt[1], x0 + 0.5 * gt[1], gt[0] - 10, x0}, {y0, y0, y0, y0, gt[3] + 10}, 1, 0);
  ASSERT_TRUE(centres[0] && centres[1] && centres[2]);
  EXPECT_NEAR(*centres[2], 0.5 * (*centres[0] + *centres[1]), 1e-4);
  EXPECT_FALSE(centres[3]);  // west of the raster
  EXPECT_FALSE(centres[4]);  // north of it
  // An overview read answers too, from the coarser level.
  const auto coarse = r.sample({x0}, {y0}, 1, 1);
  EXPECT_TRUE(coarse[0]);
}

TEST(RasterSource, ClearErrors) {
  try {
    io::raster_source r(test::test_data("bad/not_a_dataset.gpkg"));
    ADD_FAILURE();
  } catch (const error& e) {
    EXPECT_EQ(e.code(), status::input_open);
    EXPECT_NE(std::string(e.what()).find("cannot be opened as a raster"), std::string::npos);
  }
  try {
    io::raster_source r(test::test_data("missing.tif"));
    ADD_FAILURE();
  } catch (const error& e) {
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos);
  }
}

}  // namespace
}  // namespace urbandict
