#include "support/test_support.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <ogr_geometry.h>

#include "io/fingerprint.hpp"

namespace urbandict::test {
namespace fs = std::filesystem;

std::string test_data(const std::string& name) { return std::string(URBANDICT_TEST_DATA) + "/" + name; }
std::string sample_data(const std::string& name) { return std::string(URBANDICT_SAMPLE_DATA) + "/" + name; }

std::string scratch_dir(const std::string& hint) {
  std::string pattern = (fs::temp_directory_path() / ("urbandict-test-" + hint + "-XXXXXX")).string();
  char* made = ::mkdtemp(pattern.data());
  return made != nullptr ? std::string(made) : std::string();
}

std::string digest(const std::string& path) { return io::fingerprint_file(path).sha256; }

std::vector<std::pair<std::string, std::string>> digest_tree(const std::string& dir) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& entry : fs::recursive_directory_iterator(dir))
    if (entry.is_regular_file()) out.emplace_back(entry.path().string(), digest(entry.path().string()));
  std::sort(out.begin(), out.end());
  return out;
}

static std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string shell_quote(const std::string& arg) {
  std::string q = "'";
  for (char c : arg) {
    if (c == '\'') q += "'\\''";
    else q += c;
  }
  return q + "'";
}

command_result run_command(const std::string& command_line) {
  const std::string dir = scratch_dir("cmd");
  const std::string out = dir + "/out", err = dir + "/err";
  const int status = std::system((command_line + " >" + shell_quote(out) + " 2>" + shell_quote(err)).c_str());
  command_result r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  std::error_code ec;
  fs::remove_all(dir, ec);
  return r;
}

void move_rings(OGRGeometry* g, double angle, double cx, double cy, double dx, double dy, bool mirror, double scale) {
  const double ca = std::cos(angle), sa = std::sin(angle);
  const auto ring = [&](OGRSimpleCurve* r) {
    for (int i = 0; i < r->getNumPoints(); ++i) {
      const double x = (r->getX(i) - cx) * scale, y = (r->getY(i) - cy) * scale * (mirror ? -1.0 : 1.0);
      r->setPoint(i, cx + ca * x - sa * y + dx, cy + sa * x + ca * y + dy);
    }
  };
  const auto polygon = [&](OGRPolygon* p) {
    ring(p->getExteriorRing());
    for (int i = 0; i < p->getNumInteriorRings(); ++i) ring(p->getInteriorRing(i));
  };
  if (wkbFlatten(g->getGeometryType()) == wkbPolygon) {
    polygon(g->toPolygon());
  } else {
    for (auto* part : *g->toMultiPolygon()) polygon(part);
  }
}

}  // namespace urbandict::test

#include <gdal.h>
// Engine-level tests call the stages directly, without the C ABI that registers the drivers.
static const bool drivers_registered = (GDALAllRegister(), true);

#include <ogrsf_frmts.h>

namespace urbandict::test {

std::vector<layer_row> read_layer_rows(GDALDataset& ds, const std::string& layer_name) {
  OGRLayer* layer = ds.GetLayerByName(layer_name.c_str());
  if (layer == nullptr) throw std::runtime_error("no layer " + layer_name + " in " + ds.GetDescription());
  std::vector<layer_row> rows;
  for (auto& f : *layer) {
    layer_row r;
    r.fid = f->GetFID();
    for (int i = 0; i < f->GetFieldCount(); ++i) {
      const OGRFieldDefn* defn = f->GetFieldDefnRef(i);
      if (!f->IsFieldSetAndNotNull(i)) continue;
      if (defn->GetType() == OFTString) r.text[defn->GetNameRef()] = f->GetFieldAsString(i);
      else r.number[defn->GetNameRef()] = f->GetFieldAsDouble(i);
    }
    if (f->GetGeometryRef() != nullptr) r.geometry.reset(f->GetGeometryRef()->clone());
    rows.push_back(std::move(r));
  }
  return rows;
}

std::vector<layer_row> read_layer_rows(const std::string& path, const std::string& layer_name) {
  GDALDataset* ds = GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY);
  if (ds == nullptr) throw std::runtime_error("cannot open " + path);
  try {
    auto rows = read_layer_rows(*ds, layer_name);
    GDALClose(ds);
    return rows;
  } catch (...) {
    GDALClose(ds);
    throw;
  }
}

}  // namespace urbandict::test
