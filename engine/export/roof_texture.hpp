#pragma once
// The word atlas (atlas.hpp) as the roofs' texture of the glTF export: one 8-bit RGB PNG of the
// whole atlas, and per word the map from its template's coordinates (export CRS, relative to
// the word's origin; city_model.hpp) to atlas pixels, so each roof vertex gets its UV.
//
// A word's map: the similarity (no mirror) fitted from its parcel's vertices in the export CRS
// to the same vertices in its local frame (ground_frames.hpp, at its patch's origin), then the
// patch's frame to atlas pixels (column + (x - left_m) / pixel_m, row + (top_m - y) / pixel_m).
// The fit, not a CRS transform per vertex: over one parcel the two frames differ by a
// similarity far below a pixel, and the residual is reported.
#include <cstdint>
#include <map>
#include <vector>

#include "export/atlas.hpp"
#include "export/city_model.hpp"

namespace urbandict::exporting {

struct roof_texture {
  int width = 0, height = 0;                    // the atlas', pixels
  double pixel_m = 0;                           // ground size of an atlas pixel
  std::vector<std::uint8_t> png;                // the image, 8-bit RGB
  std::map<std::int64_t, similarity2> to_pixels;  // word id -> template coordinates -> atlas pixel (column, row; edges at integers)
  double max_fit_residual_m = 0;                // of the words' export-CRS -> local-frame fits
};

// The atlas as 8-bit RGB: grey for one band, the first three bands for three or more (two:
// the first as grey), each band scaled from its min..max over the valid pixels to 0..255;
// invalid pixels black. Throws urbandict::error(status::output) if GDAL cannot write PNG.
std::vector<std::uint8_t> atlas_png(const word_atlas& atlas);

// The texture of `model`'s words from the atlas made of the same result on `raster`.
// Throws urbandict::error(status::input_invalid) naming the feature when a word's parcel in
// the result does not match the model's vertex for vertex.
roof_texture make_roof_texture(const city_model& model, const io::result_dataset& result, const io::raster_source& raster, const word_atlas& atlas);

}  // namespace urbandict::exporting
