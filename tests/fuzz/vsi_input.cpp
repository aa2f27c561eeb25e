// Fuzz target: a whole `build`, through the C ABI, whose parcels and buildings are read through a
// GDAL virtual file system, from an archive that is whole or has one byte changed.
//
// Bytes: [container][the run encoding of run_input.cpp], where container
//   bits 0-1  how the GeoPackage is held: 0 in a zip (/vsizip/), 1 gzipped (/vsigzip/), 2 in a
//             tar (/vsitar/), 3 in memory (/vsimem/)
//   bit 2     one byte of the archive is changed (xor 0xff), at a place set by bits 3-7 and the
//             run encoding's first byte
// Promises: the archive is never changed and nothing is written beside it (GDAL's gzip index
// among them); the run succeeds or is refused as an input's fault (never an internal error),
// with a UTF-8 message and no output left; and from a whole archive the run gives what the plain
// file gives: the same status, structures and words.
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <unistd.h>

#include <cpl_vsi.h>

#include "core/utf8.hpp"
#include "fuzz_targets.hpp"
#include "run_support.hpp"
#include "urbandict.h"

namespace urbandict::fuzz {
namespace {

void write_vsi(const std::string& path, const std::string& bytes) {
  VSILFILE* f = VSIFOpenL(path.c_str(), "wb");
  require(f != nullptr, "cannot create " + path);
  const bool written = VSIFWriteL(bytes.data(), 1, bytes.size(), f) == bytes.size();
  require(VSIFCloseL(f) == 0 && written, "cannot write " + path);
}

std::string read_vsi(const std::string& path) {
  vsi_l_offset size = 0;
  GByte* bytes = VSIGetMemFileBuffer(path.c_str(), &size, FALSE);
  if (bytes != nullptr) return {reinterpret_cast<const char*>(bytes), static_cast<std::size_t>(size)};
  return file_bytes(path);
}

// One file in a POSIX ustar archive: a 512-byte header, the bytes padded to 512, two empty blocks.
std::string tar_of(const std::string& name, const std::string& bytes) {
  std::string header(512, '\0');
  std::memcpy(&header[0], name.data(), std::min<std::size_t>(name.size(), 99));
  std::snprintf(&header[100], 8, "%07o", 0644);
  std::snprintf(&header[108], 8, "%07o", 0);
  std::snprintf(&header[116], 8, "%07o", 0);
  std::snprintf(&header[124], 12, "%011lo", static_cast<unsigned long>(bytes.size()));
  std::snprintf(&header[136], 12, "%011o", 0);
  header[156] = '0';
  std::memcpy(&header[257], "ustar", 6);
  std::memcpy(&header[263], "00", 2);
  std::memset(&header[148], ' ', 8);
  unsigned sum = 0;
  for (const char c : header) sum += static_cast<unsigned char>(c);
  std::snprintf(&header[148], 8, "%06o", sum);
  header[155] = ' ';
  std::string tar = header + bytes;
  tar.resize((tar.size() + 511) / 512 * 512, '\0');
  tar.append(1024, '\0');
  return tar;
}

}  // namespace

void vsi_input(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return;
  const unsigned container = data[0] & 3;
  const bool changed = (data[0] & 4) != 0;
  const decoded_city d = decode_city(data + 1, size - 1);
  if (!d.any_parcel()) return;

  scratch_directory plain_dir, dir;
  const std::string plain = plain_dir.path + "/city.gpkg";
  write_city(d, plain);
  const std::string gpkg = file_bytes(plain);

  // The archive, on disk in `dir` (or in memory), and the path GDAL reads the city by.
  std::string archive, archive_name, path;
  std::string bytes;
  switch (container) {
    case 0:
      archive_name = "city.zip";
      archive = dir.path + "/" + archive_name;
      write_vsi("/vsizip/" + archive + "/city.gpkg", gpkg);
      path = "/vsizip/" + archive + "/city.gpkg";
      break;
    case 1:
      archive_name = "city.gpkg.gz";
      archive = dir.path + "/" + archive_name;
      write_vsi("/vsigzip/" + archive, gpkg);
      path = "/vsigzip/" + archive;
      break;
    case 2:
      archive_name = "city.tar";
      archive = dir.path + "/" + archive_name;
      write_vsi(archive, tar_of("city.gpkg", gpkg));
      path = "/vsitar/" + archive + "/city.gpkg";
      break;
    default:
      archive = "/vsimem/urbandict-fuzz-" + std::to_string(getpid()) + "/city.gpkg";
      write_vsi(archive, gpkg);
      path = archive;
      break;
  }
  bytes = read_vsi(archive);
  require(!bytes.empty(), "the archive " + archive + " is empty");
  if (changed) {
    bytes[(static_cast<std::size_t>(data[0] >> 3) * 7919 + static_cast<std::size_t>(size > 1 ? data[1] : 0) * 131) % bytes.size()] ^= '\xff';
    write_vsi(archive, bytes);
  }
  // A gzip written through /vsigzip/ may leave its index beside it; the run must not add one.
  std::error_code ignored;
  std::filesystem::remove(archive + ".properties", ignored);
  const std::vector<std::string> before = names_in(dir.path);

  nlohmann::json parameters = build_parameters(d, path);
  parameters["output"] = dir.path + "/dictionary.gpkg";
  const run_outcome outcome = run({{"algorithm", "build"}, {"parameters", parameters}});
  require(read_vsi(archive) == bytes, "the archive " + archive + " was modified");
  std::vector<std::string> after = names_in(dir.path);
  if (outcome.status == UD_OK) {
    after.erase(std::remove(after.begin(), after.end(), "dictionary.gpkg"), after.end());
    require(after == before, "the run left files beside its output (" + std::to_string(after.size()) + " names)");
  } else {
    require(outcome.status == UD_INPUT_OPEN || outcome.status == UD_INPUT_INVALID,
            "status " + std::to_string(outcome.status) + " (not an input's fault): " + outcome.message);
    require(!outcome.message.empty() && is_utf8(outcome.message), "a bad error message: " + outcome.message);
    require(after == before, "a failed run left files behind");
  }
  if (container == 3) VSIUnlink(archive.c_str());
  if (changed) return;

  // A whole archive reads as the plain file.
  nlohmann::json plain_parameters = build_parameters(d, plain);
  plain_parameters["output"] = plain_dir.path + "/dictionary.gpkg";
  const run_outcome direct = run({{"algorithm", "build"}, {"parameters", plain_parameters}});
  require(direct.status == outcome.status, "the plain file gave status " + std::to_string(direct.status) + ", " + path + " " +
                                               std::to_string(outcome.status) + ": " + outcome.message);
  if (direct.status != UD_OK) return;
  require(direct.report["structures"]["count"] == outcome.report["structures"]["count"], "other structures through " + path);
  require(direct.report["dictionary"]["words"] == outcome.report["dictionary"]["words"], "other words through " + path);
}

}  // namespace urbandict::fuzz
