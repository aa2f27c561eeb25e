#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <tuple>

#include <gdal_priv.h>
#include <ogr_geometry.h>

#include "core/error.hpp"
#include "export/atlas.hpp"
#include "export/city_model.hpp"
#include "export/ground_frames.hpp"
#include "io/file_output.hpp"
#include "io/gdal_errors.hpp"

namespace urbandict::exporting {
namespace {

namespace fs = std::filesystem;

// One instance's footprint on the raster's grid: its window, the pixels inside it, and the
// affine map from a pixel of the window (its own coordinates) to the atlas's pixels.
struct footprint_map {
  std::int64_t structure_id = 0, word_id = 0;
  int column = 0, row = 0, width = 0, height = 0;
  std::vector<unsigned char> inside;
  affine_map to_atlas;
};

std::vector<geom::point> flat(const std::vector<std::vector<std::vector<geom::point>>>& polygons) {
  std::vector<geom::point> all;
  for (const auto& polygon : polygons)
    for (const auto& ring : polygon) all.insert(all.end(), ring.begin(), ring.end());
  return all;
}

class footprint_mapper {
public:
  footprint_mapper(const io::result_dataset& result, const word_atlas& atlas, const io::raster_source& raster)
      : m_result(result), m_atlas(atlas), m_raster(raster),
        m_frames(result.crs_wkt, raster.info().crs.wkt, raster.info().geotransform, "raster '" + raster.info().path + "'") {
    for (const auto& w : result.words) m_words[w.word_id] = &w;
    for (const auto& p : atlas.patches) m_patches[p.word_id] = &p;
  }

  std::int64_t structure_of_word(std::int64_t word_id) const {
    const auto w = m_words.find(word_id);
    return w == m_words.end() ? 0 : w->second->structure_id;
  }

  // False when the footprint has no pixel on the raster.
  bool map(const io::result_instance& inst, footprint_map& out, rebuild_figures& figures) const {
    const std::string where = "result '" + m_result.path + "', layer instances, feature " + std::to_string(inst.fid);
    const auto word = m_words.find(inst.word_id);
    const auto patch = m_patches.find(inst.word_id);
    if (word == m_words.end() || patch == m_patches.end())
      throw error(status::input_invalid, where + ": word " + std::to_string(inst.word_id) + " is not in the dictionary layer");
    const word_patch& q = *patch->second;
    const auto g = parsed_geometry(inst.geometry, where);
    const auto w = parsed_geometry(word->second->geometry, "result '" + m_result.path + "', layer dictionary, feature " + std::to_string(word->second->fid));
    const geom::point origin = m_frames.origin_of(*g);
    const auto placed = flat(m_frames.local_polygons(*g, origin));
    const auto own = flat(m_frames.local_polygons(*w, {q.lon, q.lat}));
    if (placed.size() != own.size() || placed.size() < 2)
      throw error(status::input_invalid, where + ": its geometry has " + std::to_string(placed.size()) + " vertices, its word's " + std::to_string(own.size()) +
                                             "; an instance is its word laid vertex for vertex (was the layer edited?)");
    double residual = 0;
    const similarity2 back = fit_similarity(own, placed, inst.mirrored, residual).inverse();
    figures.max_residual_m = std::max(figures.max_residual_m, residual);
    const auto pixels = m_frames.pixel_polygons(*g);
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (const auto& p : flat(pixels)) {
      x0 = std::min(x0, p.x);
      y0 = std::min(y0, p.y);
      x1 = std::max(x1, p.x);
      y1 = std::max(y1, p.y);
    }
    const auto& info = m_raster.info();
    if (!std::isfinite(x0) || !(x1 > 0 && y1 > 0 && x0 < info.width && y0 < info.height)) return false;
    out.structure_id = inst.structure_id;
    out.word_id = inst.word_id;
    out.column = std::max(0, static_cast<int>(std::floor(x0)));
    out.row = std::max(0, static_cast<int>(std::floor(y0)));
    out.width = std::min(info.width, static_cast<int>(std::ceil(x1))) - out.column;
    out.height = std::min(info.height, static_cast<int>(std::ceil(y1))) - out.row;
    if (out.width <= 0 || out.height <= 0) return false;
    std::vector<geom::point> corners;
    for (const auto& [u, v] : {std::pair{0, 0}, {out.width, 0}, {0, out.height}, {out.width, out.height}})
      corners.push_back({static_cast<double>(out.column + u), static_cast<double>(out.row + v)});
    if (!m_frames.pixels_to_lonlat(corners)) throw error(status::input_invalid, where + ": PROJ cannot take its raster window to longitude/latitude");
    for (auto& c : corners) {
      const geom::point in_word = back.apply(m_frames.local(origin, c));
      c = {q.column + (in_word.x - q.left_m) / m_atlas.pixel_m, q.row + (q.top_m - in_word.y) / m_atlas.pixel_m};
    }
    double affine_residual = 0;
    out.to_atlas = affine_through(corners.data(), out.width, out.height, affine_residual);
    figures.max_affine_residual_px = std::max(figures.max_affine_residual_px, affine_residual);
    out.inside.assign(static_cast<std::size_t>(out.width) * static_cast<std::size_t>(out.height), 0);
    for (int j = 0; j < out.height; ++j)
      for (int i = 0; i < out.width; ++i)
        out.inside[static_cast<std::size_t>(j) * static_cast<std::size_t>(out.width) + static_cast<std::size_t>(i)] =
            inside(pixels, {out.column + i + 0.5, out.row + j + 0.5}) ? 1 : 0;
    return true;
  }

private:
  const io::result_dataset& m_result;
  const word_atlas& m_atlas;
  const io::raster_source& m_raster;
  ground_frames m_frames;
  std::map<std::int64_t, const io::result_word*> m_words;
  std::map<std::int64_t, const word_patch*> m_patches;
};

// Bilinear in the atlas between the four pixel centres around (x, y), over its valid pixels
// only (their weights renormalised); false when none of the four is valid.
bool atlas_value(const word_atlas& atlas, geom::point at, std::vector<double>& out) {
  const double u = at.x - 0.5, v = at.y - 0.5;
  const int i0 = static_cast<int>(std::floor(u)), j0 = static_cast<int>(std::floor(v));
  const double fu = u - i0, fv = v - j0;
  double weight = 0;
  std::fill(out.begin(), out.end(), 0.0);
  for (int dj = 0; dj <= 1; ++dj)
    for (int di = 0; di <= 1; ++di) {
      const int i = i0 + di, j = j0 + dj;
      if (i < 0 || j < 0 || i >= atlas.width || j >= atlas.height) continue;
      const std::size_t k = static_cast<std::size_t>(j) * static_cast<std::size_t>(atlas.width) + static_cast<std::size_t>(i);
      if (!atlas.valid[k]) continue;
      const double wgt = (di ? fu : 1 - fu) * (dj ? fv : 1 - fv);
      weight += wgt;
      for (std::size_t b = 0; b < out.size(); ++b) out[b] += wgt * atlas.pixels[b][k];
    }
  if (!(weight > 1e-12)) return false;
  for (auto& value : out) value /= weight;
  return true;
}

// A full-grid working GeoTIFF in the scratch directory, removed with this object.
class working_image {
public:
  working_image(const std::string& path, const io::raster_info& info, double nodata) : m_path(path) {
    io::gdal_error_capture gdal_errors;
    GDALDriver* gtiff = GetGDALDriverManager()->GetDriverByName("GTiff");
    const char* const options[] = {"TILED=YES", "SPARSE_OK=TRUE", "BIGTIFF=IF_SAFER", nullptr};
    m_ds.reset(gtiff->Create(path.c_str(), info.width, info.height, info.bands, GDALGetDataTypeByName(info.band_types.front().c_str()),
                             const_cast<char**>(options)));
    if (!m_ds) throw error(status::output, "cannot write the working image '" + path + "'" + io::gdal_says(gdal_errors));
    m_ds->SetGeoTransform(const_cast<double*>(info.geotransform));
    OGRSpatialReference srs;
    srs.importFromWkt(info.crs.wkt.c_str());
    m_ds->SetSpatialRef(&srs);
    for (int b = 1; b <= info.bands; ++b) {
      m_ds->GetRasterBand(b)->SetNoDataValue(nodata);
      m_ds->GetRasterBand(b)->Fill(nodata);
    }
  }
  ~working_image() {
    m_ds.reset();
    std::error_code ec;
    fs::remove(m_path, ec);
  }
  GDALDataset& dataset() { return *m_ds; }
  void rw(GDALRWFlag flag, int band, int column, int row, int width, int height, std::vector<double>& values) {
    if (m_ds->GetRasterBand(band)->RasterIO(flag, column, row, width, height, values.data(), width, height, GDT_Float64, 0, 0, nullptr) != CE_None)
      throw error(status::output, "cannot write the working image '" + m_path + "'");
  }

private:
  std::string m_path;
  std::unique_ptr<GDALDataset> m_ds;
};

}  // namespace

namespace {

// The original's full grid copied into a working image, in strips (outside the footprints the
// rebuilt image keeps the original's pixels when asked).
void copy_original(const io::raster_source& raster, working_image& into) {
  const auto& info = raster.info();
  constexpr int strip = 256;
  for (int row = 0; row < info.height; row += strip) {
    const int rows = std::min(strip, info.height - row);
    for (int b = 1; b <= info.bands; ++b) {
      auto values = raster.read_window(b, 0, row, info.width, rows);
      into.rw(GF_Write, b, 0, row, info.width, rows, values);
    }
  }
}

std::int64_t pixels_of(const instance_picture& p) { return std::count(p.inside.begin(), p.inside.end(), 1); }

// Keeps the `wanted` most telling pictures: an instance of another structure's word before one
// that is its own word (nothing to see), then the most pixels, then the lower structure id.
void keep_picture(std::vector<instance_picture>& kept, instance_picture picture, std::int64_t pixels, std::size_t wanted) {
  auto rank = [](const instance_picture& p, std::int64_t n) { return std::make_tuple(p.word_structure_id != p.structure_id, n, -p.structure_id); };
  kept.push_back(std::move(picture));
  std::vector<std::int64_t> counts_of;
  for (const auto& p : kept) counts_of.push_back(&p == &kept.back() ? pixels : pixels_of(p));
  std::vector<std::size_t> order(kept.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return rank(kept[a], counts_of[a]) > rank(kept[b], counts_of[b]); });
  std::vector<instance_picture> best;
  for (std::size_t i = 0; i < order.size() && i < wanted; ++i) best.push_back(std::move(kept[order[i]]));
  kept = std::move(best);
}

bool counts(double value, const std::optional<double>& nodata) { return std::isfinite(value) && !(nodata && value == *nodata); }

// Pass one: each band's range over the footprints, the PSNR's and SSIM's L.
std::vector<double> data_ranges(const io::result_dataset& result, const io::raster_source& raster, const footprint_mapper& mapper,
                                rebuild_figures& scratch, const progress& p) {
  const auto& info = raster.info();
  std::vector<double> lo(static_cast<std::size_t>(info.bands), INFINITY), hi(static_cast<std::size_t>(info.bands), -INFINITY);
  for (std::size_t n = 0; n < result.instances.size(); ++n) {
    p.check();
    footprint_map m;
    if (!mapper.map(result.instances[n], m, scratch)) continue;
    for (int b = 1; b <= info.bands; ++b) {
      const auto values = raster.read_window(b, m.column, m.row, m.width, m.height);
      for (std::size_t k = 0; k < values.size(); ++k)
        if (m.inside[k] && counts(values[k], info.nodata)) {
          lo[static_cast<std::size_t>(b - 1)] = std::min(lo[static_cast<std::size_t>(b - 1)], values[k]);
          hi[static_cast<std::size_t>(b - 1)] = std::max(hi[static_cast<std::size_t>(b - 1)], values[k]);
        }
    }
  }
  std::vector<double> range(lo.size());
  for (std::size_t b = 0; b < range.size(); ++b) range[b] = hi[b] > lo[b] ? hi[b] - lo[b] : 1.0;
  return range;
}

}  // namespace

rebuild_figures rebuild_ortho(const io::result_dataset& result, const word_atlas& atlas, const io::raster_source& raster,
                              const rebuild_options& o, const progress& p) {
  const auto& info = raster.info();
  const footprint_mapper mapper(result, atlas, raster);
  rebuild_figures figures;
  figures.data_range = data_ranges(result, raster, mapper, figures, p.sub(0.0, 0.3));
  figures.max_residual_m = figures.max_affine_residual_px = 0;
  const bool integer = GDALDataTypeIsInteger(static_cast<GDALDataType>(atlas.data_type)) != 0;
  const std::string scratch = (fs::path(o.scratch_dir) / ".urbandict-working-").string();
  working_image footprints(scratch + "footprints.tif", info, atlas.nodata);
  std::optional<working_image> rebuilt;
  if (!o.tif.empty()) {
    rebuilt.emplace(scratch + "rebuilt.tif", info, atlas.nodata);
    if (o.background_copy) copy_original(raster, *rebuilt);
  }
  const std::size_t bands = static_cast<std::size_t>(info.bands);
  std::vector<double> value(bands);
  const progress rebuilding = p.sub(0.3, 0.85);
  for (std::size_t n = 0; n < result.instances.size(); ++n) {
    p.check();
    const auto& inst = result.instances[n];
    instance_image_error e{inst.structure_id, inst.word_id, 0, std::nullopt, std::nullopt};
    footprint_map m;
    if (!mapper.map(inst, m, figures)) {
      ++figures.off_raster;
      figures.instances.push_back(e);
      continue;
    }
    const std::size_t count = m.inside.size();
    std::vector<std::vector<double>> original(bands), made(bands), kept(bands);
    for (std::size_t b = 0; b < bands; ++b) {
      const int band = static_cast<int>(b) + 1;
      original[b] = raster.read_window(band, m.column, m.row, m.width, m.height);
      made[b].assign(count, atlas.nodata);
      if (rebuilt) rebuilt->rw(GF_Read, band, m.column, m.row, m.width, m.height, made[b]);
      kept[b].assign(count, atlas.nodata);
      footprints.rw(GF_Read, band, m.column, m.row, m.width, m.height, kept[b]);
    }
    std::vector<unsigned char> measured(count, 0);
    for (int j = 0; j < m.height; ++j)
      for (int i = 0; i < m.width; ++i) {
        const std::size_t k = static_cast<std::size_t>(j) * static_cast<std::size_t>(m.width) + static_cast<std::size_t>(i);
        if (!m.inside[k]) continue;
        ++e.pixels;
        for (std::size_t b = 0; b < bands; ++b) kept[b][k] = original[b][k];
        if (!atlas_value(atlas, m.to_atlas.apply(i + 0.5, j + 0.5), value)) {
          ++figures.unfilled;
          continue;
        }
        bool all_count = true;
        for (std::size_t b = 0; b < bands; ++b) {
          made[b][k] = integer ? std::round(value[b]) : value[b];
          all_count = all_count && counts(original[b][k], info.nodata);
        }
        measured[k] = all_count ? 1 : 0;
      }
    image_error_sums sums;
    for (std::size_t b = 0; b < bands; ++b) {
      sums.add(image_error(original[b], made[b], measured, m.width, m.height, figures.data_range[b]));
      const int band = static_cast<int>(b) + 1;
      if (rebuilt) rebuilt->rw(GF_Write, band, m.column, m.row, m.width, m.height, made[b]);
      footprints.rw(GF_Write, band, m.column, m.row, m.width, m.height, kept[b]);
    }
    figures.pixels += e.pixels;
    figures.overall.add(sums);
    e.psnr_db = psnr_db(sums);
    e.ssim = mean_ssim(sums);
    if (o.pictures > 0) {
      instance_picture picture{e.structure_id, e.word_id, mapper.structure_of_word(e.word_id), m.width, m.height,
                               std::move(original), std::move(made), std::move(measured), e.psnr_db, e.ssim};
      keep_picture(figures.pictures, std::move(picture), e.pixels, o.pictures);
    }
    figures.instances.push_back(e);
    rebuilding.report(static_cast<double>(n + 1) / static_cast<double>(result.instances.size()), "rebuilding the orthophoto");
  }
  // The original's bytes over the same footprints: written as the rebuilt image is, measured,
  // removed.
  const std::string footprint_cog = scratch + "footprints-cog.tif";
  write_cog(footprints.dataset(), footprint_cog, o.compression);
  std::error_code ec;
  figures.footprint_bytes = static_cast<std::int64_t>(fs::file_size(footprint_cog, ec));
  fs::remove(footprint_cog, ec);
  p.report(0.9, "writing the orthophoto");
  if (rebuilt) write_cog(rebuilt->dataset(), o.tif, o.compression);
  p.report(1.0, "orthophoto written");
  return figures;
}

}  // namespace urbandict::exporting
