// How a result records its inputs' paths, and how a rereading command finds them again:
// relative to the result first, then absolute; virtual paths as given.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "io/input_paths.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

namespace fs = std::filesystem;

TEST(InputPaths, RecordsAbsoluteAndRelativeToTheResult) {
  const auto r = io::record_input_path("/data/city/parcels.gpkg", "/data/out/run1/result.gpkg");
  EXPECT_EQ(r.absolute, "/data/city/parcels.gpkg");
  EXPECT_EQ(r.relative, "../../city/parcels.gpkg");
  // Beside the result, and with . and .. in the way.
  EXPECT_EQ(io::record_input_path("/data/./out/../city/p.shp", "/data/city/r.gpkg").relative, "p.shp");
  // A relative input is taken from the working directory.
  const auto here = io::record_input_path("in.gpkg", "out/r.gpkg");
  EXPECT_EQ(here.absolute, (fs::current_path() / "in.gpkg").lexically_normal().string());
  EXPECT_EQ(here.relative, "../in.gpkg");
}

TEST(InputPaths, VirtualPathsAndConnectionStringsAreKeptAsGiven) {
  for (const char* path : {"/vsizip/data/city.zip/parcels.shp", "/vsicurl/https://example.org/p.gpkg", "PG:dbname=city", "https://example.org/p.geojson"}) {
    const auto r = io::record_input_path(path, "/data/out/r.gpkg");
    EXPECT_EQ(r.absolute, std::string(path));
    EXPECT_FALSE(r.relative) << path;
  }
}

TEST(InputPaths, ResolvesRelativeFirstThenAbsolute) {
  const std::string dir = test::scratch_dir("input-paths");
  fs::create_directories(dir + "/a/out");
  fs::create_directories(dir + "/b");
  std::ofstream(dir + "/a/p.gpkg") << "x";
  std::ofstream(dir + "/b/p.gpkg") << "x";
  // Both exist: the relative one wins.
  auto found = io::resolve_input_path(dir + "/a/out/r.gpkg", std::string("../p.gpkg"), dir + "/b/p.gpkg", "p.gpkg");
  ASSERT_TRUE(found);
  EXPECT_EQ(found->path, dir + "/a/p.gpkg");
  EXPECT_EQ(found->found, "relative");
  // The relative one leads nowhere: the absolute one.
  found = io::resolve_input_path(dir + "/a/out/r.gpkg", std::string("../../q.gpkg"), dir + "/b/p.gpkg", "p.gpkg");
  ASSERT_TRUE(found);
  EXPECT_EQ(found->path, dir + "/b/p.gpkg");
  EXPECT_EQ(found->found, "absolute");
  // Neither exists: nothing.
  EXPECT_FALSE(io::resolve_input_path(dir + "/a/out/r.gpkg", std::string("../../q.gpkg"), dir + "/c/p.gpkg", "p.gpkg"));
  // An older result: the path as given.
  found = io::resolve_input_path(dir + "/a/out/r.gpkg", std::nullopt, std::nullopt, "given/p.gpkg");
  ASSERT_TRUE(found);
  EXPECT_EQ(found->path, "given/p.gpkg");
  EXPECT_EQ(found->found, "as_recorded");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace urbandict
