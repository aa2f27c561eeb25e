#include "io/fingerprint.hpp"

#include <array>
#include <memory>

#include <cpl_vsi.h>
#include <openssl/evp.h>

#include "core/error.hpp"

namespace urbandict::io {

file_fingerprint fingerprint_file(const std::string& path) {
  // Through GDAL's virtual file system, as GDAL read the source: a path in /vsizip/,
  // /vsigzip/ or /vsicurl/ is a file too, and its bytes are those GDAL read.
  std::unique_ptr<VSILFILE, int (*)(VSILFILE*)> file(VSIFOpenL(path.c_str(), "rb"), &VSIFCloseL);
  if (!file) throw error(status::input_open, "cannot read '" + path + "' to fingerprint it");
  std::unique_ptr<EVP_MD_CTX, void (*)(EVP_MD_CTX*)> digest(EVP_MD_CTX_new(), &EVP_MD_CTX_free);
  EVP_DigestInit_ex(digest.get(), EVP_sha256(), nullptr);
  std::array<unsigned char, 1 << 16> block{};
  file_fingerprint result;
  result.path = path;
  std::size_t got = 0;
  while ((got = VSIFReadL(block.data(), 1, block.size(), file.get())) > 0) {
    EVP_DigestUpdate(digest.get(), block.data(), got);
    result.bytes += got;
  }
  std::array<unsigned char, EVP_MAX_MD_SIZE> md{};
  unsigned int md_size = 0;
  EVP_DigestFinal_ex(digest.get(), md.data(), &md_size);
  static const char* hex = "0123456789abcdef";
  for (unsigned int i = 0; i < md_size; ++i) {
    result.sha256 += hex[md[i] >> 4];
    result.sha256 += hex[md[i] & 15];
  }
  return result;
}

}  // namespace urbandict::io
