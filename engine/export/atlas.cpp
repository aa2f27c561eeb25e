#include "export/atlas.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include <gdal_priv.h>
#include <ogr_geometry.h>

#include "core/error.hpp"
#include "export/city_model.hpp"
#include "export/ground_frames.hpp"
#include "export/raster_window.hpp"

namespace urbandict::exporting {
namespace {

constexpr double margin_px = 2.0;   // around a word's parcel, so the bilinear reads near its edge have neighbours
constexpr double valid_px = 1.5;    // how far outside the parcel a patch pixel is kept

struct cut_patch {
  word_patch patch;
  std::vector<std::vector<double>> pixels;  // per band, width x height
  std::vector<unsigned char> valid;
};

// The window of one word: its parcel's bounding box in its local frame, with the margin.
cut_patch frame_patch(const ground_frames& frames, const io::result_word& word, double pixel_m, const std::string& where,
                      std::vector<std::vector<std::vector<geom::point>>>& local) {
  const auto g = parsed_geometry(word.geometry, where);
  const geom::point origin = frames.origin_of(*g);
  local = frames.local_polygons(*g, origin);
  double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
  for (const auto& polygon : local)
    for (const auto& ring : polygon)
      for (const auto& q : ring) {
        x0 = std::min(x0, q.x);
        y0 = std::min(y0, q.y);
        x1 = std::max(x1, q.x);
        y1 = std::max(y1, q.y);
      }
  if (!std::isfinite(x0) || !std::isfinite(x1) || !std::isfinite(origin.x))
    throw error(status::input_invalid, where + ": PROJ cannot take its parcel to longitude/latitude");
  cut_patch cut;
  cut.patch.word_id = word.word_id;
  cut.patch.lon = origin.x;
  cut.patch.lat = origin.y;
  cut.patch.left_m = x0 - margin_px * pixel_m;
  cut.patch.top_m = y1 + margin_px * pixel_m;
  cut.patch.width = static_cast<int>(std::ceil((x1 - x0) / pixel_m + 2 * margin_px));
  cut.patch.height = static_cast<int>(std::ceil((y1 - y0) / pixel_m + 2 * margin_px));
  return cut;
}

// The patch pixels near the parcel: its rings in patch pixels, grown by valid_px (GEOS, through OGR).
std::vector<std::vector<std::vector<geom::point>>> valid_area(const std::vector<std::vector<std::vector<geom::point>>>& local,
                                                              const word_patch& patch, double pixel_m) {
  OGRMultiPolygon parcel;
  for (const auto& polygon : local) {
    OGRPolygon pg;
    for (const auto& ring : polygon) {
      OGRLinearRing r;
      for (const auto& q : ring) r.addPoint((q.x - patch.left_m) / pixel_m, (patch.top_m - q.y) / pixel_m);
      r.closeRings();
      pg.addRing(&r);
    }
    parcel.addGeometry(&pg);
  }
  std::unique_ptr<OGRGeometry> grown(parcel.Buffer(valid_px, 4));
  if (!grown) grown.reset(parcel.clone());
  return polygons_of(*grown);
}

// Reads the raster into the patch: each patch pixel centre mapped to the raster by the affine
// map through the patch's corners.
void fill_patch(const ground_frames& frames, const io::raster_source& raster, double pixel_m, const std::string& where,
                const std::vector<std::vector<std::vector<geom::point>>>& local, cut_patch& cut, double& max_residual) {
  word_patch& patch = cut.patch;
  const geom::point origin{patch.lon, patch.lat};
  const double w = patch.width, h = patch.height;
  std::vector<geom::point> corners;
  for (const auto& [u, v] : {std::pair{0.0, 0.0}, {w, 0.0}, {0.0, h}, {w, h}})
    corners.push_back(frames.lonlat_of_local(origin, {patch.left_m + u * pixel_m, patch.top_m - v * pixel_m}));
  if (!frames.lonlat_to_pixels(corners)) throw error(status::input_invalid, where + ": PROJ cannot take its patch into the raster's CRS");
  double residual = 0;
  const affine_map to_raster = affine_through(corners.data(), w, h, residual);
  max_residual = std::max(max_residual, residual);
  double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
  for (const auto& c : corners) {
    x0 = std::min(x0, c.x);
    y0 = std::min(y0, c.y);
    x1 = std::max(x1, c.x);
    y1 = std::max(y1, c.y);
  }
  const raster_window window = read_raster_window(raster, x0, y0, x1, y1);
  const auto near = valid_area(local, patch, pixel_m);
  const std::size_t count = static_cast<std::size_t>(patch.width) * static_cast<std::size_t>(patch.height);
  const int bands = raster.info().bands;
  cut.pixels.assign(static_cast<std::size_t>(bands), std::vector<double>(count, 0.0));
  cut.valid.assign(count, 0);
  std::vector<double> value(static_cast<std::size_t>(bands));
  for (int j = 0; j < patch.height; ++j)
    for (int i = 0; i < patch.width; ++i) {
      const geom::point centre{i + 0.5, j + 0.5};
      if (!inside(near, centre)) continue;
      const geom::point at = to_raster.apply(centre.x, centre.y);
      if (!window.bilinear(at.x, at.y, value)) continue;
      const std::size_t k = static_cast<std::size_t>(j) * static_cast<std::size_t>(patch.width) + static_cast<std::size_t>(i);
      cut.valid[k] = 1;
      for (int b = 0; b < bands; ++b) cut.pixels[static_cast<std::size_t>(b)][k] = value[static_cast<std::size_t>(b)];
    }
}

// Rows of patches, the tallest first (then by word id), in an image about as wide as it is tall.
void pack(std::vector<cut_patch>& cuts, word_atlas& atlas) {
  double area = 0;
  int widest = 1;
  for (const auto& c : cuts) {
    area += static_cast<double>(c.patch.width) * c.patch.height;
    widest = std::max(widest, c.patch.width);
  }
  const int width = std::max(widest, static_cast<int>(std::ceil(std::sqrt(area) * 1.1)));
  std::vector<std::size_t> order(cuts.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return cuts[a].patch.height > cuts[b].patch.height; });
  int x = 0, y = 0, row_height = 0;
  for (const std::size_t i : order) {
    word_patch& p = cuts[i].patch;
    if (x + p.width > width) {
      x = 0;
      y += row_height;
      row_height = 0;
    }
    p.column = x;
    p.row = y;
    x += p.width;
    row_height = std::max(row_height, p.height);
  }
  atlas.width = width;
  atlas.height = std::max(1, y + row_height);
}

}  // namespace

word_atlas make_atlas(const io::result_dataset& result, const io::raster_source& raster, const progress& p) {
  const auto& info = raster.info();
  const std::string what = "raster '" + info.path + "'";
  if (!info.pixel_size_m || !(*info.pixel_size_m > 0)) throw error(status::input_invalid, what + ": its ground pixel size cannot be measured");
  if (result.words.empty()) throw error(status::input_invalid, "result '" + result.path + "': its dictionary layer is empty");
  const ground_frames frames(result.crs_wkt, info.crs.wkt, info.geotransform, what);
  word_atlas atlas;
  atlas.pixel_m = *info.pixel_size_m;
  atlas.bands = info.bands;
  atlas.data_type = GDALGetDataTypeByName(info.band_types.front().c_str());
  atlas.nodata = info.nodata.value_or(0.0);
  std::vector<cut_patch> cuts;
  for (std::size_t i = 0; i < result.words.size(); ++i) {
    p.check();
    const auto& word = result.words[i];
    const std::string where = "result '" + result.path + "', layer dictionary, feature " + std::to_string(word.fid);
    std::vector<std::vector<std::vector<geom::point>>> local;
    cut_patch cut = frame_patch(frames, word, atlas.pixel_m, where, local);
    fill_patch(frames, raster, atlas.pixel_m, where, local, cut, atlas.max_affine_residual_px);
    if (std::none_of(cut.valid.begin(), cut.valid.end(), [](unsigned char v) { return v != 0; })) ++atlas.words_off_raster;
    cuts.push_back(std::move(cut));
    p.report(0.9 * static_cast<double>(i + 1) / static_cast<double>(result.words.size()), "atlas: patches");
  }
  if (atlas.words_off_raster == static_cast<std::int64_t>(cuts.size()))
    throw error(status::input_invalid, what + " covers none of the " + std::to_string(cuts.size()) + " words of result '" + result.path +
                                           "' (is it the orthophoto of another place?)");
  pack(cuts, atlas);
  const std::size_t count = static_cast<std::size_t>(atlas.width) * static_cast<std::size_t>(atlas.height);
  atlas.pixels.assign(static_cast<std::size_t>(atlas.bands), std::vector<double>(count, atlas.nodata));
  atlas.valid.assign(count, 0);
  for (auto& cut : cuts) {
    const word_patch& q = cut.patch;
    for (int j = 0; j < q.height; ++j)
      for (int i = 0; i < q.width; ++i) {
        const std::size_t from = static_cast<std::size_t>(j) * static_cast<std::size_t>(q.width) + static_cast<std::size_t>(i);
        if (!cut.valid[from]) continue;
        const std::size_t to = static_cast<std::size_t>(q.row + j) * static_cast<std::size_t>(atlas.width) + static_cast<std::size_t>(q.column + i);
        atlas.valid[to] = 1;
        for (int b = 0; b < atlas.bands; ++b) atlas.pixels[static_cast<std::size_t>(b)][to] = cut.pixels[static_cast<std::size_t>(b)][from];
      }
    atlas.patches.push_back(q);
  }
  std::sort(atlas.patches.begin(), atlas.patches.end(), [](const word_patch& a, const word_patch& b) { return a.word_id < b.word_id; });
  p.report(1.0, "atlas: packed");
  return atlas;
}

void write_atlas_image(const word_atlas& atlas, const std::string& tif, image_compression compression) {
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  const auto type = static_cast<GDALDataType>(atlas.data_type);
  std::unique_ptr<GDALDataset> ds(mem->Create("", atlas.width, atlas.height, atlas.bands, type, nullptr));
  if (!ds) throw error(status::output, "cannot make the atlas image in memory");
  for (int b = 1; b <= atlas.bands; ++b) {
    GDALRasterBand* band = ds->GetRasterBand(b);
    band->SetNoDataValue(atlas.nodata);
    auto& pixels = const_cast<std::vector<double>&>(atlas.pixels[static_cast<std::size_t>(b - 1)]);
    if (band->RasterIO(GF_Write, 0, 0, atlas.width, atlas.height, pixels.data(), atlas.width, atlas.height, GDT_Float64, 0, 0, nullptr) != CE_None)
      throw error(status::output, "cannot make the atlas image in memory");
  }
  write_cog(*ds, tif, compression);
}

std::int64_t atlas_bytes(const word_atlas& atlas, const std::string& scratch_dir, image_compression compression) {
  const std::string working = (std::filesystem::path(scratch_dir) / ".urbandict-working-atlas.tif").string();
  write_atlas_image(atlas, working, compression);
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(working, ec);
  std::filesystem::remove(working, ec);
  return (ec ? 0 : static_cast<std::int64_t>(bytes)) + static_cast<std::int64_t>(atlas_table_csv(atlas).size());
}

std::string atlas_table_csv(const word_atlas& atlas) {
  std::ostringstream out;
  out.precision(17);
  out << "word_id,column,row,width,height,pixel_m,origin_lon,origin_lat,left_m,top_m\n";
  for (const auto& p : atlas.patches)
    out << p.word_id << ',' << p.column << ',' << p.row << ',' << p.width << ',' << p.height << ',' << atlas.pixel_m << ',' << p.lon << ','
        << p.lat << ',' << p.left_m << ',' << p.top_m << '\n';
  return out.str();
}

}  // namespace urbandict::exporting
