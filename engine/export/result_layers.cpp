#include "export/result_layers.hpp"

#include <gdal_priv.h>
#include <ogrsf_frmts.h>

#include "core/error.hpp"
#include "io/file_output.hpp"
#include "io/gdal_errors.hpp"
#include "io/result_source.hpp"

namespace urbandict::exporting {

void dataset_closer::operator()(GDALDataset* ds) const noexcept {
  if (ds != nullptr) GDALClose(ds);
}

dataset_ptr open_result(const std::string& path) {
  io::gdal_error_capture gdal_errors;
  io::check_not_special_file(path, "result");
  const char* const drivers[] = {"GPKG", "SQLite", nullptr};
  dataset_ptr ds(GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY, drivers, nullptr, nullptr));
  if (!ds) throw error(status::input_open, "result '" + path + "': cannot open it as a GeoPackage written by urbandict build" + io::gdal_says(gdal_errors));
  if (ds->GetLayerByName("dictionary") == nullptr)
    throw error(status::input_invalid, "result '" + path + "': has no 'dictionary' layer; give the output of urbandict build");
  // An export copies what the result holds: a value changed after urbandict wrote it is named,
  // not copied as a number it never was.
  for (int i = 0; i < ds->GetLayerCount(); ++i) io::check_numeric_fields(*ds, path, ds->GetLayer(i)->GetName());
  return ds;
}

}  // namespace urbandict::exporting
