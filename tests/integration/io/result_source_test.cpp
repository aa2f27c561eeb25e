// Reading a real build output back (io::read_result): every layer, its fields by name, the
// geometries in the layers' CRS, the request from the run table; and files that are not a
// urbandict result refused, naming the file, the layer and the field.
#include <gtest/gtest.h>

#include <filesystem>
#include <set>

#include <gdal_priv.h>
#include <nlohmann/json.hpp>
#include <ogrsf_frmts.h>

#include "core/error.hpp"
#include "core/progress.hpp"
#include "io/result_source.hpp"
#include "run/run.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// One Bubeneč build per test process, shared by the cases below.
const std::string& bubenec_result() {
  static const std::string path = [] {
    const std::string out = test::scratch_dir("result") + "/bubenec.gpkg";
    const std::string g = test::sample_data("bubenec.gpkg");
    const json request = {{"algorithm", "build"},
                          {"parameters", {{"parcels", g}, {"parcels_layer", "plots"}, {"buildings", g}, {"buildings_layer", "buildings"},
                                          {"eps", 1.0}, {"output", out}}}};
    run::execute(request.dump(), progress());
    return out;
  }();
  return path;
}

template <typename Fn>
std::string error_of(Fn&& fn) {
  try {
    fn();
  } catch (const error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ResultSource, ReadsEveryLayerOfABuild) {
  const io::result_dataset r = io::read_result(bubenec_result());
  EXPECT_EQ(r.request["algorithm"], "build");
  EXPECT_EQ(r.request["parameters"]["eps"], 1.0);
  EXPECT_EQ(r.build_parameters, r.request["parameters"]);
  EXPECT_EQ(r.build_parameters["parcels_layer"], "plots");
  EXPECT_NE(r.run.at("input.parcels.files").find("sha256"), std::string::npos);
  EXPECT_EQ(r.run.at("count.structures"), "406");
  EXPECT_NE(r.run.count("version.gdal"), 0u);
  EXPECT_NE(r.crs_wkt.find("\"EPSG\",3857"), std::string::npos) << r.crs_wkt;

  ASSERT_EQ(r.structures.size(), 406u);
  ASSERT_EQ(r.instances.size(), 406u);
  ASSERT_FALSE(r.words.empty());
  EXPECT_EQ(r.run.at("metric.words"), std::to_string(r.words.size()));
  // Words referenced by instances are the dictionary's; members add up to the structures.
  std::set<std::int64_t> word_ids;
  std::int64_t members = 0;
  for (const auto& w : r.words) {
    word_ids.insert(w.word_id);
    members += w.member_count;
    EXPECT_LE(w.max_error_m, 1.0);
  }
  EXPECT_EQ(members, 406);
  std::set<std::int64_t> sites;
  for (const auto& c : r.clusters) sites.insert(c.cluster_id);
  for (const auto& i : r.instances) {
    EXPECT_TRUE(word_ids.count(i.word_id)) << i.structure_id;
    EXPECT_TRUE(sites.count(i.cluster_id)) << i.structure_id;
    EXPECT_LE(i.error_m, 1.0);
    EXPECT_GE(i.rotation_deg, 0.0);
    EXPECT_LT(i.rotation_deg, 360.0);
  }
  // Geometry is WKB in the layer CRS: it parses, and lies where the input does (Web Mercator
  // metres around Prague, x about 1.6e6).
  for (const auto* wkb : {&r.structures.front().geometry, &r.instances.front().geometry, &r.words.front().geometry, &r.clusters.front().geometry}) {
    OGRGeometry* g = nullptr;
    ASSERT_EQ(OGRGeometryFactory::createFromWkb(wkb->data(), nullptr, &g, wkb->size()), OGRERR_NONE);
    OGREnvelope e;
    g->getEnvelope(&e);
    EXPECT_NEAR(e.MinX, 1.605e6, 0.01e6);
    OGRGeometryFactory::destroyGeometry(g);
  }
  EXPECT_FALSE(r.instance_buildings.empty());
  // The tree: N leaves, each merge one node more, the roots the queue's classes.
  std::size_t roots = 0;
  for (const auto& t : r.class_tree) roots += t.parent == 0 ? 1 : 0;
  EXPECT_EQ(r.class_tree.size(), 406u + (406u - roots));
  EXPECT_EQ(r.class_tree[405].node, 406);
  EXPECT_EQ(r.class_tree[406].members, 2);
  ASSERT_FALSE(r.steps.empty());
  EXPECT_EQ(r.steps.front().step, 1);
  EXPECT_TRUE(r.steps.front().kind == "merge" || r.steps.front().kind == "join");
}

TEST(ResultSource, RefusesWhatIsNotAResult) {
  // A real GeoPackage that is not a result: no run table.
  const std::string input = test::sample_data("bubenec.gpkg");
  EXPECT_NE(error_of([&] { io::read_result(input); }).find("'" + input + "' is not a urbandict result: it has no layer 'run'"), std::string::npos);
  EXPECT_NE(error_of([&] { io::read_result("/nonexistent/r.gpkg"); }).find("'/nonexistent/r.gpkg' does not exist"), std::string::npos);

  // A copy of a result without its class tree, and one whose dictionary lost a field.
  const std::string dir = test::scratch_dir("not-result");
  const std::string no_tree = dir + "/no_tree.gpkg", no_field = dir + "/no_field.gpkg";
  fs::copy_file(bubenec_result(), no_tree);
  fs::copy_file(bubenec_result(), no_field);
  {
    GDALDataset* ds = GDALDataset::Open(no_tree.c_str(), GDAL_OF_VECTOR | GDAL_OF_UPDATE);
    ASSERT_NE(ds, nullptr);
    for (int i = 0; i < ds->GetLayerCount(); ++i)
      if (std::string(ds->GetLayer(i)->GetName()) == "class_tree") {
        ASSERT_EQ(ds->DeleteLayer(i), OGRERR_NONE);
      }
    GDALClose(ds);
    ds = GDALDataset::Open(no_field.c_str(), GDAL_OF_VECTOR | GDAL_OF_UPDATE);
    ASSERT_NE(ds, nullptr);
    OGRLayer* dictionary = ds->GetLayerByName("dictionary");
    ASSERT_EQ(dictionary->DeleteField(dictionary->GetLayerDefn()->GetFieldIndex("max_error_m")), OGRERR_NONE);
    GDALClose(ds);
  }
  EXPECT_NE(error_of([&] { io::read_result(no_tree); }).find("it has no layer 'class_tree'"), std::string::npos);
  const std::string field_error = error_of([&] { io::read_result(no_field); });
  EXPECT_NE(field_error.find("layer 'dictionary' of '" + no_field + "' has no field 'max_error_m'"), std::string::npos) << field_error;
  try {
    io::read_result(no_field);
  } catch (const error& e) {
    EXPECT_EQ(e.code(), status::input_invalid);
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace urbandict
