#include "export/cog.hpp"

#include <atomic>
#include <memory>

#include <cpl_vsi.h>
#include <gdal_priv.h>

#include "core/error.hpp"
#include "io/gdal_errors.hpp"

namespace urbandict::exporting {

image_compression compression_named(const std::string& name) {
  if (name == "jpeg") return image_compression::jpeg;
  if (name == "deflate") return image_compression::deflate;
  throw error(status::bad_request, "image compression '" + name + "' is not deflate or jpeg");
}

std::vector<std::uint8_t> png_bytes(int width, int height, const std::vector<std::vector<std::uint8_t>>& bands, status failure,
                                    const std::string& message) {
  static std::atomic<unsigned> next{0};
  const std::string name = "/vsimem/urbandict-png-" + std::to_string(next++) + ".png";
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  GDALDriver* png = GetGDALDriverManager()->GetDriverByName("PNG");
  if (mem == nullptr || png == nullptr || bands.empty()) throw error(failure, message);
  std::unique_ptr<GDALDataset> ds(mem->Create("", width, height, static_cast<int>(bands.size()), GDT_Byte, nullptr));
  if (!ds) throw error(failure, message);
  for (std::size_t b = 0; b < bands.size(); ++b)
    if (ds->GetRasterBand(static_cast<int>(b) + 1)->RasterIO(GF_Write, 0, 0, width, height, const_cast<std::uint8_t*>(bands[b].data()), width, height,
                                                             GDT_Byte, 0, 0, nullptr) != CE_None)
      throw error(failure, message);
  std::unique_ptr<GDALDataset> written(png->CreateCopy(name.c_str(), ds.get(), FALSE, nullptr, nullptr, nullptr));
  if (!written) throw error(failure, message);
  written.reset();
  vsi_l_offset length = 0;
  GByte* data = VSIGetMemFileBuffer(name.c_str(), &length, FALSE);
  std::vector<std::uint8_t> out;
  if (data != nullptr) out.assign(data, data + length);
  VSIUnlink(name.c_str());
  VSIUnlink((name + ".aux.xml").c_str());  // the PNG driver's sidecar, if it wrote one
  if (out.empty()) throw error(failure, message);
  return out;
}

void write_cog(GDALDataset& source, const std::string& path, image_compression compression) {
  io::gdal_error_capture gdal_errors;
  const GDALDataType type = source.GetRasterBand(1)->GetRasterDataType();
  const int bands = source.GetRasterCount();
  if (compression == image_compression::jpeg && (type != GDT_Byte || (bands != 1 && bands != 3)))
    throw error(status::bad_request, std::string("JPEG holds 8-bit images of 1 or 3 bands; this raster has ") + std::to_string(bands) +
                                         " band(s) of " + GDALGetDataTypeName(type) + ": use compression deflate");
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("COG");
  if (driver == nullptr) throw error(status::output, "GDAL has no COG driver");
  CPLStringList options;
  if (compression == image_compression::jpeg) {
    options.AddString("COMPRESS=JPEG");
    options.AddString("QUALITY=90");
  } else {
    options.AddString("COMPRESS=DEFLATE");
    options.AddString("PREDICTOR=YES");
  }
  // Written on this thread alone, so the bytes never depend on thread timing.
  options.AddString("NUM_THREADS=1");
  GDALDataset* out = driver->CreateCopy(path.c_str(), &source, FALSE, options.List(), GDALDummyProgress, nullptr);
  if (out == nullptr) throw error(status::output, "cannot write the image '" + path + "'" + io::gdal_says(gdal_errors));
  out->FlushCache();
  GDALClose(out);  // GDAL 3.6 says a failed close only through its error handler
  if (!gdal_errors.last_error().empty()) throw error(status::output, "cannot write the image '" + path + "'" + io::gdal_says(gdal_errors));
}

}  // namespace urbandict::exporting
