#include "export/roof_texture.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

#include <gdal_priv.h>
#include <ogr_geometry.h>

#include "core/error.hpp"
#include "export/ground_frames.hpp"

namespace urbandict::exporting {
namespace {

// One band of the atlas as bytes: min..max over the valid pixels to 0..255, invalid black.
std::vector<std::uint8_t> scaled_band(const word_atlas& atlas, const std::vector<double>& values) {
  double lo = INFINITY, hi = -INFINITY;
  for (std::size_t i = 0; i < values.size(); ++i)
    if (atlas.valid[i]) lo = std::min(lo, values[i]), hi = std::max(hi, values[i]);
  const double range = hi > lo ? hi - lo : 1.0;
  std::vector<std::uint8_t> out(values.size(), 0);
  for (std::size_t i = 0; i < values.size(); ++i)
    if (atlas.valid[i]) out[i] = static_cast<std::uint8_t>(std::clamp(std::lround(255.0 * (values[i] - lo) / range), 0L, 255L));
  return out;
}

}  // namespace

std::vector<std::uint8_t> atlas_png(const word_atlas& atlas) {
  const std::string failed = "cannot write the roofs' texture as PNG";
  if (atlas.bands < 1) throw error(status::output, failed);
  std::vector<std::vector<std::uint8_t>> rgb;
  for (int b = 0; b < 3; ++b) rgb.push_back(scaled_band(atlas, atlas.pixels[static_cast<std::size_t>(atlas.bands >= 3 ? b : 0)]));
  return png_bytes(atlas.width, atlas.height, rgb, status::output, failed);
}

roof_texture make_roof_texture(const city_model& model, const io::result_dataset& result, const io::raster_source& raster, const word_atlas& atlas) {
  const auto& info = raster.info();
  const ground_frames frames(result.crs_wkt, info.crs.wkt, info.geotransform, "raster '" + info.path + "'");
  roof_texture texture;
  texture.width = atlas.width;
  texture.height = atlas.height;
  texture.pixel_m = atlas.pixel_m;
  texture.png = atlas_png(atlas);
  std::map<std::int64_t, const io::result_word*> rows;
  for (const auto& row : result.words) rows[row.word_id] = &row;
  for (const auto& word : model.words) {
    const auto patch = std::lower_bound(atlas.patches.begin(), atlas.patches.end(), word.word_id,
                                        [](const word_patch& q, std::int64_t id) { return q.word_id < id; });
    const auto row = rows.find(word.word_id);
    if (patch == atlas.patches.end() || patch->word_id != word.word_id || row == rows.end()) continue;
    const std::string where = "result '" + result.path + "', layer dictionary, feature " + std::to_string(row->second->fid);
    const auto g = parsed_geometry(row->second->geometry, where);
    std::vector<geom::point> local;
    for (const auto& polygon : frames.local_polygons(*g, {patch->lon, patch->lat}))
      for (const auto& ring : polygon) local.insert(local.end(), ring.begin(), ring.end());
    if (local.size() != word.parcel.size() || local.size() < 2)
      throw error(status::input_invalid, where + ": its parcel has " + std::to_string(local.size()) + " vertices in its frame against " +
                                             std::to_string(word.parcel.size()) + " in the export CRS");
    double residual = 0;
    const similarity2 to_local = fit_similarity(word.parcel, local, false, residual);
    texture.max_fit_residual_m = std::max(texture.max_fit_residual_m, residual);
    // Local frame (x east, y north) -> atlas pixels (column right, row down).
    const double k = 1.0 / atlas.pixel_m;
    similarity2 t;
    t.a = k * to_local.a, t.b = k * to_local.b, t.tx = patch->column + k * (to_local.tx - patch->left_m);
    t.c = -k * to_local.c, t.d = -k * to_local.d, t.ty = patch->row + k * (patch->top_m - to_local.ty);
    texture.to_pixels[word.word_id] = t;
  }
  return texture;
}

}  // namespace urbandict::exporting
