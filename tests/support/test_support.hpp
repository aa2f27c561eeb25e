#pragma once
// Helpers shared by the tests: paths of the real data, scratch directories, file digests, and
// running the CLI as a user would.
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <ogr_geometry.h>

class GDALDataset;

namespace urbandict::test {

std::string test_data(const std::string& name);    // tests/data/<name>
std::string sample_data(const std::string& name);  // sample_gpkg/<name>

// A fresh empty directory under the build's temporary area, removed at exit of the process.
std::string scratch_dir(const std::string& hint);

// SHA-256 of a file's bytes.
std::string digest(const std::string& path);
// Digest of every regular file under a directory (path -> digest), to prove inputs unchanged.
std::vector<std::pair<std::string, std::string>> digest_tree(const std::string& dir);

struct command_result {
  int exit_code = -1;
  std::string out;
  std::string err;
};
// Runs a command line through /bin/sh, capturing stdout and stderr.
command_result run_command(const std::string& command_line);
// Quotes an argument for /bin/sh.
std::string shell_quote(const std::string& arg);

// Moves the rings of a (multi)polygon rigidly, as the tests' rotated copies of real parcels
// need: about (cx, cy) it is first scaled and, if `mirror`, reflected (y -> -y), then rotated
// counter-clockwise by `angle` radians, then translated by (dx, dy).
void move_rings(OGRGeometry* g, double angle, double cx, double cy, double dx, double dy, bool mirror = false, double scale = 1.0);

// A feature read back from a written layer: its FID, its set fields (strings as text, every
// other type as a number) and a copy of its geometry.
struct layer_row {
  std::int64_t fid = 0;
  std::map<std::string, double> number;
  std::map<std::string, std::string> text;
  std::unique_ptr<OGRGeometry> geometry;
};

// Every feature of a layer, in OGR's order. Throws std::runtime_error when the file cannot be
// opened or has no such layer.
std::vector<layer_row> read_layer_rows(GDALDataset& ds, const std::string& layer_name);
std::vector<layer_row> read_layer_rows(const std::string& path, const std::string& layer_name);

}  // namespace urbandict::test
