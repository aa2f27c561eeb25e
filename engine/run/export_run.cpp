#include "run/export_run.hpp"

#include <filesystem>
#include <map>

#include <gdal_priv.h>
#include <ogrsf_frmts.h>

#include "core/error.hpp"
#include "export/atlas.hpp"
#include "export/city_model.hpp"
#include "export/cityjson.hpp"
#include "export/gltf.hpp"
#include "export/result_layers.hpp"
#include "export/staged_output.hpp"
#include "export/vector_export.hpp"
#include "geom/geos.hpp"
#include "io/file_output.hpp"
#include "io/fingerprint.hpp"
#include "io/raster_source.hpp"
#include "io/result_source.hpp"

namespace urbandict::run {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The target's extension must say what the file is, so a file is never misnamed.
void check_extension(const std::string& target, const std::string& format, const std::vector<std::string>& allowed) {
  const std::string name = lower(fs::path(target).filename().string());
  for (const auto& e : allowed)
    if (ends_with(name, e)) return;
  std::string list;
  for (const auto& e : allowed) list += (list.empty() ? "" : " or ") + e;
  throw error(status::bad_request, "parameters.export_output: '" + target + "' does not end in " + list + ", as format " + format + " writes");
}

// What the result holds, for the report's common sections.
void describe_result(const std::string& path, json& report) {
  const auto ds = exporting::open_result(path);
  const auto fingerprint = io::fingerprint_file(path);
  report["inputs"] = {{"result", {{"path", path}, {"files", json::array({{{"path", fingerprint.path}, {"bytes", fingerprint.bytes}, {"sha256", fingerprint.sha256}}})}}}};
  OGRLayer* instances = ds->GetLayerByName("instances");
  report["structures"] = {{"count", instances != nullptr ? instances->GetFeatureCount() : 0}};
  json by_reason = json::object();
  std::int64_t rejected = 0;
  if (OGRLayer* layer = ds->GetLayerByName("rejected")) {
    for (auto& f : *layer) {
      ++rejected;
      const std::string reason = f->GetFieldAsString("reason");
      by_reason[reason] = by_reason.value(reason, 0) + 1;
    }
  }
  report["rejected"] = {{"count", rejected}, {"by_reason", by_reason}};
}

std::int64_t bytes_of(const std::string& path) {
  std::error_code ec;
  const auto n = fs::file_size(path, ec);
  return ec ? 0 : static_cast<std::int64_t>(n);
}

json optional_number(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

std::string image_errors_csv(const exporting::rebuild_figures& figures) {
  std::string text = "structure_id,word_id,pixels,psnr_db,ssim\n";
  char line[160];
  for (const auto& e : figures.instances) {
    std::snprintf(line, sizeof line, "%lld,%lld,%lld,", static_cast<long long>(e.structure_id), static_cast<long long>(e.word_id),
                  static_cast<long long>(e.pixels));
    text += line;
    if (e.psnr_db) text += (std::snprintf(line, sizeof line, "%.4f", *e.psnr_db), line);
    text += ',';
    if (e.ssim) text += (std::snprintf(line, sizeof line, "%.6f", *e.ssim), line);
    text += '\n';
  }
  return text;
}

// atlas and ortho: the word atlas cut from the raster, and the orthophoto rebuilt from it
// (export/atlas.hpp); either way the rebuild's error and bytes are measured and reported.
json export_image(const algorithms::export_params& p, const std::string& result, const std::string& format, const std::string& target, bool overwrite,
                  io::input_files& inputs, const progress& progress) {
  const std::string raster_path = p.raster.value_or(std::string());
  if (raster_path.empty())
    throw error(status::bad_request, "parameters.raster: format " + format + " needs the orthophoto it cuts the words from (raster, --raster)");
  check_extension(target, format, {".tif", ".tiff"});
  inputs.add_dataset(raster_path);
  const auto compression = exporting::compression_named(std::string(name(p.image_compression)));
  const std::string table = fs::path(target).stem().string() + ".csv";
  exporting::staged_output out(target, false, overwrite, inputs);
  out.check_writable(table);
  const io::result_dataset dataset = io::read_result(result);
  const io::raster_source raster(raster_path);
  const exporting::word_atlas atlas = exporting::make_atlas(dataset, raster, progress.sub(0.0, 0.3));
  const std::string scratch = fs::path(out.staged(table)).parent_path().string();
  exporting::rebuild_options o;
  o.compression = compression;
  o.scratch_dir = scratch;
  o.background_copy = p.background == algorithms::choice::background::copy;
  std::int64_t atlas_bytes = 0;
  const std::string atlas_csv = exporting::atlas_table_csv(atlas);
  if (format == "atlas") {
    exporting::write_atlas_image(atlas, out.staged_target(), compression);
    io::write_file(out.staged(table), atlas_csv, true, inputs);
    atlas_bytes = bytes_of(out.staged_target()) + bytes_of(out.staged(table));
  } else {
    // The atlas this orthophoto is rebuilt from, measured as export atlas would write it.
    atlas_bytes = exporting::atlas_bytes(atlas, scratch, compression);
    o.tif = out.staged_target();
  }
  const exporting::rebuild_figures figures = exporting::rebuild_ortho(dataset, atlas, raster, o, progress.sub(0.3, 0.98));
  if (format == "ortho") io::write_file(out.staged(table), image_errors_csv(figures), true, inputs);
  progress.report(1.0, "done");
  out.commit();
  std::int64_t raster_bytes = 0;
  for (const auto& f : raster.info().files) raster_bytes += static_cast<std::int64_t>(f.bytes);
  return {{"raster", raster_path},
          {"pixel_m", atlas.pixel_m},
          {"compression", std::string(name(p.image_compression))},
          {"words", atlas.patches.size()},
          {"words_off_raster", atlas.words_off_raster},
          {"atlas", {{"width", atlas.width}, {"height", atlas.height}, {"max_affine_residual_px", atlas.max_affine_residual_px}}},
          {"rebuilt",
           {{"instances", figures.instances.size()}, {"off_raster", figures.off_raster}, {"pixels", figures.pixels}, {"unfilled", figures.unfilled},
            {"psnr_db", optional_number(exporting::psnr_db(figures.overall))}, {"ssim", optional_number(exporting::mean_ssim(figures.overall))},
            {"data_range", figures.data_range}, {"max_placement_residual_m", figures.max_residual_m},
            {"max_affine_residual_px", figures.max_affine_residual_px}}},
          {"bytes",
           {{"atlas", atlas_bytes}, {"original_over_footprints", figures.footprint_bytes}, {"raster_files", raster_bytes},
            {"atlas_share", figures.footprint_bytes > 0 ? json(static_cast<double>(atlas_bytes) / static_cast<double>(figures.footprint_bytes)) : json(nullptr)}}}};
}

}  // namespace

json export_result(const algorithms::export_params& p, const progress& progress) {
  const std::string& result = p.result;
  const std::string& target = p.export_output;
  const std::string format(name(p.format)), which(name(p.export_layers));
  json report;
  describe_result(result, report);
  json section = {{"format", format}};
  // The result and every file GDAL reads with it: no file the export writes may be one.
  io::input_files inputs;
  inputs.add_dataset(result);

  static const std::map<std::string, exporting::vector_format> vector_formats = {
      {"gpkg", exporting::vector_format::gpkg}, {"shapefile", exporting::vector_format::shapefile},
      {"geojson", exporting::vector_format::geojson}, {"csv", exporting::vector_format::csv}};
  if (const auto v = vector_formats.find(format); v != vector_formats.end()) {
    const auto layers = exporting::layers_to_export(result, which);
    const bool directory = exporting::one_layer_per_file(v->second) && which == "all";
    if (!directory) check_extension(target, format, {exporting::extension_of(v->second)});
    exporting::staged_output out(target, directory, p.overwrite, inputs);
    // Every file the export will write (a Shapefile's sidecars, the .qml styles), checked
    // before any work: none is an input, and beside a file target none exists without overwrite.
    for (const auto& name : exporting::files_written(v->second, layers, directory, target)) out.check_writable(name);
    json renamed = json::object();
    const json written = exporting::export_vector_layers(result, layers, v->second, directory, out, renamed, progress.sub(0.0, 0.98));
    progress.report(1.0, "done");
    out.commit();
    section["layers"] = which;
    section["directory"] = directory;
    if (v->second == exporting::vector_format::shapefile) section["shapefile_fields"] = renamed;
    static const std::map<std::string, std::string> drivers = {{"gpkg", "GPKG"}, {"shapefile", "ESRI Shapefile"}, {"geojson", "GeoJSON"}, {"csv", "CSV"}};
    report["output"] = {{"path", target}, {"driver", drivers.at(format)}, {"layers", written}};
  } else if (format == "atlas" || format == "ortho") {
    section["image"] = export_image(p, result, format, target, p.overwrite, inputs, progress);
    report["output"] = {{"path", target}, {"driver", "COG"}, {"layers", json::array()}};
  } else {
    const bool cityjson = format == "cityjson";
    check_extension(target, format, cityjson ? std::vector<std::string>{".json"} : std::vector<std::string>{".glb"});
    if (!cityjson && p.raster) inputs.add_dataset(*p.raster);  // the glb's roof texture reads it
    io::check_file_target(target, p.overwrite, inputs);
    const exporting::city_model model = exporting::read_city_model(result, p.default_height_m, progress.sub(0.0, 0.7));
    // An empty model is refused rather than written: it is always a missing height or a
    // dictionary of bare parcels, and the message says which.
    if (model.instances.empty())
      throw error(status::input_invalid, "result '" + result + "': nothing to draw in 3D: of its " + std::to_string(model.structures) + " structures, " +
                                             std::to_string(model.skipped_no_buildings) + " have a word without buildings and " +
                                             std::to_string(model.skipped_no_height) + " a word without a height" +
                                             (model.skipped_no_height > 0 ? " (give default_height_m, --default-height)" : ""));
    const std::string title = "urbandict reconstruction of " + fs::path(result).filename().string();
    if (cityjson) {
      const std::string text = exporting::city_json(model, title).dump();
      progress.report(1.0, "done");
      io::write_file(target, text, p.overwrite, inputs);
    } else {
      geom::geos_context geos;
      const auto instancing = p.gltf_instancing == algorithms::choice::gltf_instancing::none ? exporting::gltf_instancing::none : exporting::gltf_instancing::gpu;
      std::optional<exporting::roof_texture> texture;
      if (p.raster) {
        // The roofs textured with the word atlas of the same result (atlas.hpp, roof_texture.hpp).
        const io::result_dataset dataset = io::read_result(result);
        const io::raster_source raster(*p.raster);
        texture = exporting::make_roof_texture(model, dataset, raster, exporting::make_atlas(dataset, raster, progress.sub(0.7, 0.95)));
        section["texture"] = {{"raster", *p.raster}, {"width", texture->width}, {"height", texture->height},
                              {"words", texture->to_pixels.size()}, {"png_bytes", texture->png.size()},
                              {"pixel_m", texture->pixel_m}, {"max_fit_residual_m", texture->max_fit_residual_m}};
      }
      const auto bytes = exporting::glb(geos, model, title, instancing, texture ? &*texture : nullptr);
      progress.report(1.0, "done");
      io::write_file(target, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()), p.overwrite, inputs);
    }
    section["crs"] = {{"name", model.crs.name}, {"authority", model.crs.authority}, {"from_result", model.crs.from_result}, {"reason", model.crs.reason}};
    section["default_height_m"] = p.default_height_m;
    if (!cityjson) section["instancing"] = std::string(name(p.gltf_instancing));
    section["words"] = {{"in_result", model.words_in_result}, {"exported", model.words.size()}, {"default_height", model.words_defaulted}};
    section["structures"] = {{"in_result", model.structures}, {"exported", model.instances.size()},
                             {"skipped_no_buildings", model.skipped_no_buildings}, {"skipped_no_height", model.skipped_no_height}};
    section["placement"] = {{"max_residual_m", model.max_residual_m}, {"max_scale_deviation", model.max_scale_deviation},
                            {"max_grid_rotation_difference_deg", model.max_grid_rotation_difference_deg}};
    report["output"] = {{"path", target}, {"driver", cityjson ? "CityJSON 2.0" : "glTF 2.0 binary"},
                        {"layers", json::array({{{"name", "instances"}, {"features", model.instances.size()}}})}};
  }
  report["export"] = section;
  return report;
}

}  // namespace urbandict::run
