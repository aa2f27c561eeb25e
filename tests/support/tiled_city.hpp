#pragma once
// Tiled cities made from the real samples: whole copies of a sample's block, each turned by a
// random angle about the block's centre into its own cell of a square grid, the cells far
// enough apart that no two copies meet. Every shape is a real one, moved rigidly (or, with
// `distort`, stretched and sheared first), so the tests and benchmarks know which copies are
// alike. The same options give the same file.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <map>
#include <string>

namespace urbandict::test {

struct tiling {
  std::string sample;          // a file of sample_gpkg/
  std::string layer;           // its layer of polygons
  std::string output_layer;    // the written layer's name
  std::size_t copies = 1;      // whole copies of the block (the last one cut by max_features)
  std::size_t max_features = std::numeric_limits<std::size_t>::max();
  int epsg = 0;                // taken into this CRS first (0: the layer's own)
  double gap = 1000.0;         // a cell is the block's diagonal plus this, in the CRS's units
  double distort = 0.0;        // D > 0: each copy stretched by [1 - D, 1 + D] along x and y and sheared by up to D / 2
  unsigned seed = 1;
  bool source_fields = false;  // write `src` (the shape's index in the block) and `copy`
};

// Writes the tiled layer as a new GeoPackage at `path` (written beside it and renamed when
// complete, so an interrupted run leaves no half file) and returns the source shape (index in
// the block, in the sample's order) of each written FID. Throws std::runtime_error when the
// sample cannot be read or the file written.
std::map<std::int64_t, std::size_t> write_tiled_city(const std::string& path, const tiling& t);

}  // namespace urbandict::test
