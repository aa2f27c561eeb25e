// synthesize on real files: Bubeneč from its own dictionary reproduces its instances; no placed
// building leaves its parcel or comes closer than the setback (checked here with GEOS in a local
// azimuthal-equidistant CRS of each parcel, through OGR and PROJ alone); another city's parcels
// are each fitted or reported, never lost.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <memory>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>
#include <ogrsf_frmts.h>

#include "core/error.hpp"
#include "run/run.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

using nlohmann::json;

json run(const std::string& algorithm, const json& parameters) {
  return json::parse(run::execute(json({{"algorithm", algorithm}, {"parameters", parameters}}).dump(), progress()));
}

json bubenec_inputs() {
  return {{"parcels", test::sample_data("bubenec.gpkg")}, {"parcels_layer", "plots"},
          {"buildings", test::sample_data("bubenec.gpkg")}, {"buildings_layer", "buildings"}};
}

struct dataset_closer {
  void operator()(GDALDataset* ds) const noexcept { GDALClose(ds); }
};
using dataset_ptr = std::unique_ptr<GDALDataset, dataset_closer>;

dataset_ptr open(const std::string& path) {
  dataset_ptr ds(GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY, nullptr, nullptr, nullptr));
  EXPECT_TRUE(ds) << path;
  return ds;
}

using row = urbandict::test::layer_row;

// Every row of a layer, keyed by one integer field (several rows per key for buildings).
std::multimap<std::int64_t, row> rows(GDALDataset& ds, const char* layer_name, const char* key) {
  std::multimap<std::int64_t, row> out;
  for (auto& r : urbandict::test::read_layer_rows(ds, layer_name)) {
    const auto k = r.number.find(key);
    const std::int64_t at = k == r.number.end() ? 0 : static_cast<std::int64_t>(k->second);
    out.emplace(at, std::move(r));
  }
  return out;
}

// The parcel and its buildings in metres of an azimuthal-equidistant CRS centred on the parcel
// (ground metres in every direction near it); then the rule with GEOS: every building inside the
// parcel (to a millimetre) and at least setback_m from its boundary. Returns how many break it.
std::size_t breaking(const OGRSpatialReference& layer_srs, const OGRGeometry& parcel, const std::vector<const OGRGeometry*>& buildings,
                     double setback_m) {
  OGRPoint centroid;
  EXPECT_EQ(parcel.Centroid(&centroid), OGRERR_NONE);
  OGRSpatialReference lonlat;
  lonlat.SetWellKnownGeogCS("WGS84");
  lonlat.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  std::unique_ptr<OGRCoordinateTransformation> to_lonlat(OGRCreateCoordinateTransformation(&layer_srs, &lonlat));
  double x = centroid.getX(), y = centroid.getY();
  EXPECT_TRUE(to_lonlat && to_lonlat->Transform(1, &x, &y));
  OGRSpatialReference local;
  local.importFromProj4(("+proj=aeqd +lat_0=" + std::to_string(y) + " +lon_0=" + std::to_string(x) + " +datum=WGS84 +units=m").c_str());
  local.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  std::unique_ptr<OGRCoordinateTransformation> to_local(OGRCreateCoordinateTransformation(&layer_srs, &local));
  EXPECT_TRUE(to_local);
  std::unique_ptr<OGRGeometry> p(parcel.clone());
  EXPECT_EQ(p->transform(to_local.get()), OGRERR_NONE);
  std::unique_ptr<OGRGeometry> tolerant(p->Buffer(1e-3));
  std::unique_ptr<OGRGeometry> boundary(p->Boundary());
  std::size_t count = 0;
  for (const OGRGeometry* b : buildings) {
    std::unique_ptr<OGRGeometry> g(b->clone());
    EXPECT_EQ(g->transform(to_local.get()), OGRERR_NONE);
    if (!tolerant->Contains(g.get()) || g->Distance(boundary.get()) < setback_m - 1e-6) ++count;
  }
  return count;
}

struct building_check {
  std::size_t checked = 0;
  std::size_t breaking = 0;
};

// Every synthetic building against its synthetic parcel, in ground metres.
building_check check_every_building(GDALDataset& ds, double setback_m) {
  const auto parcels = rows(ds, "synthetic_parcels", "parcel_fid");
  const auto buildings = rows(ds, "synthetic_buildings", "parcel_fid");
  const OGRSpatialReference* srs = ds.GetLayerByName("synthetic_parcels")->GetSpatialRef();
  OGRSpatialReference layer_srs(*srs);
  layer_srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  building_check out;
  for (const auto& [fid, parcel] : parcels) {
    const auto [first, last] = buildings.equal_range(fid);
    std::vector<const OGRGeometry*> on_it;
    for (auto b = first; b != last; ++b) on_it.push_back(b->second.geometry.get());
    EXPECT_EQ(static_cast<double>(on_it.size()), parcel.number.at("building_count")) << "parcel " << fid;
    if (on_it.empty()) continue;
    out.breaking += breaking(layer_srs, *parcel.geometry, on_it, setback_m);
    out.checked += on_it.size();
  }
  EXPECT_EQ(out.checked, buildings.size()) << "every synthetic building stands on a synthetic parcel";
  return out;
}

// The largest distance by which `placed` reaches outside `parcel` (layer units; 0 when inside).
double reach_outside(const OGRGeometry& placed, const OGRGeometry& parcel) {
  std::unique_ptr<OGRGeometry> outside(placed.Difference(&parcel));
  if (!outside || outside->IsEmpty()) return 0.0;
  // The farthest point of the part outside, from the parcel: its vertices are the candidates.
  double reach = 0;
  std::unique_ptr<OGRGeometry> boundary(outside->Boundary());
  auto visit = [&](const OGRLineString& line) {
    for (int i = 0; i < line.getNumPoints(); ++i) {
      OGRPoint p;
      line.getPoint(i, &p);
      reach = std::max(reach, p.Distance(&parcel));
    }
  };
  const OGRGeometry* g = boundary.get();
  if (g == nullptr) return 0.0;
  if (const auto* line = dynamic_cast<const OGRLineString*>(g)) visit(*line);
  if (const auto* lines = dynamic_cast<const OGRGeometryCollection*>(g))
    for (int i = 0; i < lines->getNumGeometries(); ++i)
      if (const auto* line = dynamic_cast<const OGRLineString*>(lines->getGeometryRef(i))) visit(*line);
  return reach;
}

class SynthesizeBubenec : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    dir = new std::string(test::scratch_dir("synthesize"));
    json p = bubenec_inputs();
    p["eps"] = 1.0;
    p["output"] = *dir + "/bubenec.gpkg";
    build = new json(run("build", p));
  }
  static void TearDownTestSuite() {
    delete build;
    delete dir;
  }
  static std::string* dir;
  static json* build;
};
std::string* SynthesizeBubenec::dir = nullptr;
json* SynthesizeBubenec::build = nullptr;

// The dictionary's own parcels and buildings give back its instances: the same word, the same
// rotation, the same error (to the rounding of the words' buildings through the result's
// coordinates). The only parcels that differ are those where the rule against leaving a parcel
// refuses the build's word: the build lays a word's buildings as they are, but Bubeneč's
// buildings overhang their plots by slivers, and a word's buildings laid on another parcel
// stick out where the two parcels differ. Each such parcel is checked: the build's word is the
// one synthesis tried first, at the build's error, and its buildings (the build's
// instance_buildings cut to the word's own parcel) do reach outside the parcel.
TEST_F(SynthesizeBubenec, ReproducesItsInstances) {
  json p = bubenec_inputs();
  p["result"] = *dir + "/bubenec.gpkg";
  p["output"] = *dir + "/same.gpkg";
  const json report = run("synthesize", p);
  const auto& s = report["synthesis"];
  EXPECT_EQ(s["parcels"], 406);
  EXPECT_EQ(s["words"], (*build)["dictionary"]["words"]);
  EXPECT_EQ(s["eps"], 1.0);
  EXPECT_EQ(s["weights"]["building"], 1.0) << "the new parcels have buildings: the result's channels are all used";

  const auto result = open(*dir + "/bubenec.gpkg");
  const auto out = open(*dir + "/same.gpkg");
  const auto instances = rows(*result, "instances", "parcel_fid");
  const auto instance_buildings = rows(*result, "instance_buildings", "structure_id");
  const auto structures = rows(*result, "structures", "structure_id");
  const auto fitted = rows(*out, "synthetic_parcels", "parcel_fid");
  const auto unfitted = rows(*out, "unfitted", "parcel_fid");
  const double step = 360.0 / 64;
  std::size_t same = 0, refused = 0;
  for (const auto& [fid, inst] : instances) {
    const auto word = static_cast<std::int64_t>(inst.number.at("word_id"));
    const double error = inst.number.at("error_m");
    if (const auto f = fitted.find(fid); f != fitted.end()) {
      EXPECT_EQ(static_cast<std::int64_t>(f->second.number.at("word_id")), word) << "parcel " << fid;
      const double turn = std::remainder(f->second.number.at("rotation_deg") - inst.number.at("rotation_deg"), 360.0);
      EXPECT_LE(std::abs(turn), step) << "parcel " << fid;
      EXPECT_LT(std::abs(turn), 1e-4) << "parcel " << fid;
      EXPECT_NEAR(f->second.number.at("error_m"), error, 1e-4) << "parcel " << fid;
      EXPECT_EQ(f->second.number.at("mirrored"), inst.number.at("mirrored"));
      ++same;
      continue;
    }
    const auto u = unfitted.find(fid);
    ASSERT_NE(u, unfitted.end()) << "parcel " << fid << " is neither fitted nor reported";
    EXPECT_EQ(u->second.text.at("reason"), "no_room") << "parcel " << fid;
    EXPECT_EQ(static_cast<std::int64_t>(u->second.number.at("best_word_id")), word) << "parcel " << fid;
    EXPECT_NEAR(u->second.number.at("best_error_m"), error, 1e-4) << "parcel " << fid;
    // The build's word on this parcel, its buildings cut to the word's parcel as laid there.
    const auto structure = static_cast<std::int64_t>(inst.number.at("structure_id"));
    const auto [first, last] = instance_buildings.equal_range(structure);
    ASSERT_NE(first, last) << "parcel " << fid << ": refused, so its word must have buildings";
    const OGRGeometry& own_parcel = *structures.find(structure)->second.geometry;
    double reach = 0;
    for (auto b = first; b != last; ++b) {
      std::unique_ptr<OGRGeometry> kept(b->second.geometry->Intersection(inst.geometry.get()));
      reach = std::max(reach, reach_outside(*kept, own_parcel));
    }
    EXPECT_GT(reach, 1.6e-3) << "parcel " << fid << ": its word's buildings stay on it, yet it was refused";
    ++refused;
  }
  EXPECT_EQ(same + refused, 406u);
  EXPECT_EQ(fitted.size() + unfitted.size(), 406u);
  EXPECT_GT(same, 350u);
  EXPECT_EQ(s["fitted"], same);
  EXPECT_EQ(s["unfitted"], refused);
  const auto buildings = check_every_building(*out, 0.0);
  EXPECT_EQ(buildings.checked, s["buildings"].get<std::size_t>());
  EXPECT_EQ(buildings.breaking, 0u) << "a synthetic building leaves its parcel";
}

// With a setback, every placed building keeps it; parcels lose words, never gain a violation.
// (Bubeneč's plots alone, compared on their outline: most of its buildings stand on a plot
// edge, and half a metre is as much as a few of its words keep.)
TEST_F(SynthesizeBubenec, EveryBuildingKeepsTheSetback) {
  json p = {{"result", *dir + "/bubenec.gpkg"}, {"parcels", test::sample_data("bubenec.gpkg")}, {"parcels_layer", "plots"}};
  p["output"] = *dir + "/flush.gpkg";
  const json flush = run("synthesize", p);
  p["setback_m"] = 0.5;
  p["output"] = *dir + "/setback.gpkg";
  const json report = run("synthesize", p);
  const auto out = open(*dir + "/setback.gpkg");
  const auto kept = check_every_building(*out, 0.5);
  EXPECT_GT(kept.checked, 0u) << "some words keep 0.5 m from every edge";
  EXPECT_EQ(kept.checked, report["synthesis"]["buildings"].get<std::size_t>());
  EXPECT_EQ(kept.breaking, 0u) << "a synthetic building comes within the setback";
  EXPECT_GT(report["synthesis"]["unfitted"].get<int>(), flush["synthesis"]["unfitted"].get<int>()) << "a setback refuses more than the plain rule";
  EXPECT_LT(report["synthesis"]["buildings"].get<int>(), flush["synthesis"]["buildings"].get<int>());
  for (const auto& [fid, u] : rows(*out, "unfitted", "parcel_fid"))
    if (u.text.at("reason") == "no_room") {
      EXPECT_NE(u.text.at("detail").find("closer than 0.500 m"), std::string::npos) << u.text.at("detail");
    }
  // The check has teeth: without the setback, buildings do come within half a metre.
  const auto plain = open(*dir + "/flush.gpkg");
  EXPECT_EQ(check_every_building(*plain, 0.0).breaking, 0u);
  EXPECT_GT(check_every_building(*plain, 0.5).breaking, 0u);
}

// Another city's parcels (Tenerife, no buildings) in Bubeneč's style: a mix of fitted and
// unfitted parcels, every parcel accounted for once, each row consistent with eps.
TEST_F(SynthesizeBubenec, AnotherCityIsFittedOrReported) {
  const json p = {{"result", *dir + "/bubenec.gpkg"}, {"parcels", test::sample_data("tenerife.gpkg")}, {"parcels_layer", "parcels"},
                  {"eps", 2.0}, {"setback_m", 0.5}, {"output", *dir + "/tenerife.gpkg"}};
  const json report = run("synthesize", p);
  const auto& s = report["synthesis"];
  EXPECT_EQ(s["eps"], 2.0) << "the request's eps replaces the result's";
  EXPECT_EQ(s["weights"]["building"], 0.0) << "parcels without buildings are compared on the parcel channel";
  const auto out = open(*dir + "/tenerife.gpkg");
  const auto fitted = rows(*out, "synthetic_parcels", "parcel_fid");
  const auto unfitted = rows(*out, "unfitted", "parcel_fid");
  const auto rejected = rows(*out, "rejected", "source_fid");
  EXPECT_GT(fitted.size(), 50u);
  EXPECT_GT(unfitted.size(), 10u);
  std::multiset<std::int64_t> seen;
  for (const auto* layer : {&fitted, &unfitted})
    for (const auto& [fid, r] : *layer) {
      std::stringstream fids(r.text.at("parcel_fids"));
      for (std::string id; std::getline(fids, id, ',');) seen.insert(std::stoll(id));
    }
  for (const auto& [fid, r] : rejected)
    if (r.text.at("source") == "parcels") seen.insert(fid);
  EXPECT_EQ(seen.size(), 186u) << "every Tenerife parcel is fitted, unfitted or rejected";
  EXPECT_EQ(std::set<std::int64_t>(seen.begin(), seen.end()).size(), 186u) << "and only once";
  for (const auto& [fid, r] : fitted) {
    EXPECT_LE(r.number.at("error_m"), 2.0);
    EXPECT_GT(r.number.at("iou"), 0.0);
  }
  for (const auto& [fid, r] : unfitted) {
    if (r.text.at("reason") == "no_word_within_eps") {
      EXPECT_GT(r.number.at("best_error_m"), 2.0) << "parcel " << fid;
    } else {
      EXPECT_LE(r.number.at("best_error_m"), 2.0) << "parcel " << fid;
    }
  }
  EXPECT_EQ(s["fitted"].get<std::size_t>() + s["unfitted"].get<std::size_t>(), 186u);
  EXPECT_EQ(check_every_building(*out, 0.5).breaking, 0u);
}

TEST_F(SynthesizeBubenec, RefusesWhatIsNotABuildResult) {
  json p = bubenec_inputs();
  p["result"] = test::sample_data("bubenec.gpkg");
  p["output"] = *dir + "/never.gpkg";
  try {
    run("synthesize", p);
    FAIL() << "a plain GeoPackage was taken for a result";
  } catch (const error& e) {
    EXPECT_EQ(e.code(), status::input_invalid);
    EXPECT_NE(std::string(e.what()).find("bubenec.gpkg' is not a urbandict result"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::ifstream(*dir + "/never.gpkg").good());
}

}  // namespace
}  // namespace urbandict
