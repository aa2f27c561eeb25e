#pragma once
// Reducing image data, the paper's first use of a dictionary: the orthophoto over the
// structures kept as the words' patches alone (the word atlas), and the orthophoto rebuilt from
// them, with its error against the original and its bytes against the original's.
//
// - A word's patch is cut in the word's local metric frame (azimuthal equidistant at its
//   parcel's centroid, x east, y north; ground_frames.hpp), at the raster's ground resolution
//   at its centre, from the raster as it is (any CRS), bilinear from a window at full
//   resolution. Pixels more than 1.5 pixels outside the word's parcel are nodata: rebuilding
//   an instance never reads them, since an instance maps inside its word.
// - The patches are packed in rows, the tallest first, into one image; a table (CSV) gives each
//   word's window in it and its frame, enough with the instances layer to rebuild every
//   structure's pixels.
// - The rebuild, on the raster's own grid and CRS: each pixel inside an instance's footprint
//   takes its word's patch, laid by the similarity that maps the word's parcel onto the
//   instance's, vertex for vertex, in their two local frames (mirror as the instance says;
//   city_model.hpp's fit, whose residual is reported); bilinear in the patch. Outside every
//   footprint the pixels are nodata, or the original's (background copy).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/progress.hpp"
#include "export/cog.hpp"
#include "export/image_error.hpp"
#include "io/raster_source.hpp"
#include "io/result_source.hpp"

namespace urbandict::exporting {

struct word_patch {
  std::int64_t word_id = 0;
  int column = 0, row = 0, width = 0, height = 0;  // its window in the atlas, pixels
  double lon = 0, lat = 0;                         // the origin of the word's local frame
  double left_m = 0, top_m = 0;                    // the frame's coordinates of the window's top-left corner
};

struct word_atlas {
  double pixel_m = 0;  // ground size of a patch pixel
  int width = 0, height = 0, bands = 0;
  int data_type = 0;   // GDALDataType of the raster's first band, which every band is written as
  double nodata = 0;   // the raster's, or 0 when it declares none
  std::vector<word_patch> patches;            // by word id
  std::vector<std::vector<double>> pixels;    // per band, row-major; nodata where not valid
  std::vector<unsigned char> valid;           // per pixel: read from the raster, near a word
  double max_affine_residual_px = 0;          // of the patches' pixel maps, in raster pixels
  std::int64_t words_off_raster = 0;          // words with no pixel of theirs on the raster (their patch is all nodata)
};

// Throws urbandict::error(status::input_invalid) naming the result's feature when PROJ cannot
// take a word to the raster, and naming the raster when it covers none of the words.
word_atlas make_atlas(const io::result_dataset& result, const io::raster_source& raster, const progress& p);

// The atlas as a Cloud-Optimised GeoTIFF (GDAL's COG driver, overviews included) at `tif`,
// and its table as CSV text. JPEG takes only 8-bit rasters of 1 or 3 bands: else
// urbandict::error(status::bad_request).
void write_atlas_image(const word_atlas& atlas, const std::string& tif, image_compression compression);
std::string atlas_table_csv(const word_atlas& atlas);
// The bytes export atlas writes for this atlas (the GeoTIFF and its table), measured by writing
// the image into `scratch_dir` and removing it.
std::int64_t atlas_bytes(const word_atlas& atlas, const std::string& scratch_dir, image_compression compression);

struct instance_image_error {
  std::int64_t structure_id = 0, word_id = 0;
  std::int64_t pixels = 0;               // raster pixels inside its footprint
  std::optional<double> psnr_db, ssim;   // none: no pixel of it on the raster
};

// One instance's window on the raster's grid, band by band, as the original has it and as it
// was rebuilt, for a picture of the two side by side.
struct instance_picture {
  std::int64_t structure_id = 0, word_id = 0, word_structure_id = 0;
  int width = 0, height = 0;
  std::vector<std::vector<double>> original, rebuilt;  // per band, row-major
  std::vector<unsigned char> inside;                   // 1 inside the footprint and rebuilt
  std::optional<double> psnr_db, ssim;
};

struct rebuild_figures {
  std::vector<instance_image_error> instances;
  image_error_sums overall;
  std::vector<double> data_range;        // per band: L, max - min of the original over the footprints
  std::int64_t pixels = 0;               // footprint pixels rebuilt (each pixel once per instance over it)
  std::int64_t unfilled = 0;             // of those, found no valid patch pixel (left as the background)
  std::int64_t off_raster = 0;           // instances with no pixel on the raster
  std::int64_t footprint_bytes = 0;      // the original over the footprints, written as the atlas is
  double max_residual_m = 0;             // of the placements' fits
  double max_affine_residual_px = 0;     // of the footprints' pixel maps, in patch pixels
  // The instances with the most footprint pixels whose word is another structure (else any),
  // up to rebuild_options::pictures, the largest first.
  std::vector<instance_picture> pictures;
};

struct rebuild_options {
  std::string tif;                 // the rebuilt orthophoto, a COG; "": figures only
  bool background_copy = false;    // outside the footprints: the original's pixels, not nodata
  image_compression compression = image_compression::deflate;
  std::string scratch_dir;         // where the full-grid working files go (then removed)
  std::size_t pictures = 0;        // instances to keep as instance_picture
};

rebuild_figures rebuild_ortho(const io::result_dataset& result, const word_atlas& atlas, const io::raster_source& raster,
                              const rebuild_options& o, const progress& p);

}  // namespace urbandict::exporting
