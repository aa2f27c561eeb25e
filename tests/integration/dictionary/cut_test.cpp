// The cut algorithm on real Bubeneč builds: cutting the class tree of an eps = 2 m build
// against fresh builds (local_search none, lambda 0) at the same eps; the guarantee at the cut
// eps for every instance; the words target; and the cut's refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include <gdal_priv.h>
#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "core/progress.hpp"
#include "dictionary/discover.hpp"
#include "io/result_source.hpp"
#include "run/run.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json run_request(const std::string& algorithm, json parameters) {
  parameters["overwrite"] = true;
  return json::parse(run::execute(json({{"algorithm", algorithm}, {"parameters", parameters}}).dump(), progress()));
}

json bubenec(double eps, const std::string& local_search, const std::string& output) {
  const std::string g = test::sample_data("bubenec.gpkg");
  return {{"parcels", g}, {"parcels_layer", "plots"}, {"buildings", g}, {"buildings_layer", "buildings"},
          {"eps", eps}, {"local_search", local_search}, {"output", output}};
}

// A dictionary as its classes: representative structure_id -> members, and each instance.
struct classes {
  std::map<std::int64_t, std::set<std::int64_t>> members;
  std::map<std::int64_t, io::result_instance> instance;  // by structure_id
  std::map<std::int64_t, std::int64_t> rep_of;          // structure_id -> its word's structure_id
};

classes classes_of(const std::string& path) {
  const io::result_dataset r = io::read_result(path);
  std::map<std::int64_t, std::int64_t> word_structure;
  for (const auto& w : r.words) word_structure[w.word_id] = w.structure_id;
  classes c;
  for (const auto& i : r.instances) {
    const std::int64_t rep = word_structure.at(i.word_id);
    c.members[rep].insert(i.structure_id);
    c.instance[i.structure_id] = i;
    c.rep_of[i.structure_id] = rep;
  }
  return c;
}

class Cut : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    dir = test::scratch_dir("cut");
    from = dir + "/eps2.gpkg";
    run_request("build", bubenec(2.0, "retire", from));
  }
  static void TearDownTestSuite() { fs::remove_all(dir); }
  static std::string dir, from;
};
std::string Cut::dir, Cut::from;

// Every instance under its class's representative and within the cut eps; one per structure.
void expect_guarantee(const classes& c, double eps) {
  EXPECT_EQ(c.instance.size(), 406u);
  for (const auto& [id, i] : c.instance) EXPECT_LE(i.error_m, eps) << "structure " << id;
}

TEST_F(Cut, AtTheBuildsOwnEpsItIsTheBuildsQueue) {
  // The tree is the queue's, so cut at the build's eps it is a fresh build without the local
  // search, to the bit.
  const json report = run_request("cut", {{"result", from}, {"eps", 2.0}, {"output", dir + "/cut2.gpkg"}});
  run_request("build", bubenec(2.0, "none", dir + "/fresh2.gpkg"));
  const classes cut = classes_of(dir + "/cut2.gpkg"), fresh = classes_of(dir + "/fresh2.gpkg");
  EXPECT_EQ(cut.members, fresh.members);
  for (const auto& [id, i] : fresh.instance) {
    EXPECT_EQ(cut.instance.at(id).error_m, i.error_m) << id;
    EXPECT_EQ(cut.instance.at(id).rotation_deg, i.rotation_deg) << id;
    EXPECT_EQ(cut.instance.at(id).mirrored, i.mirrored) << id;
  }
  EXPECT_EQ(report["algorithm"], "cut");
  EXPECT_EQ(report["cut"]["from_eps"], 2.0);
  EXPECT_EQ(report["dictionary"]["words"], fresh.members.size());
  // Retired words come back: the local search is not rerun by a cut.
  EXPECT_GT(report["dictionary"]["words"].get<int>(), io::read_result(from).words.size());
}

TEST_F(Cut, AgreesWithAFreshBuildWhereTheGreedyOrderIsTheSame) {
  // At 0.25 m the queue took the same merges in the same order: the same dictionary, bit for bit.
  run_request("cut", {{"result", from}, {"eps", 0.25}, {"output", dir + "/cut025.gpkg"}});
  run_request("build", bubenec(0.25, "none", dir + "/fresh025.gpkg"));
  const classes cut025 = classes_of(dir + "/cut025.gpkg"), fresh025 = classes_of(dir + "/fresh025.gpkg");
  EXPECT_EQ(cut025.members, fresh025.members);
  expect_guarantee(cut025, 0.25);

  // At 1 m it is not always the same order. The queue keys an untried merge of two small
  // classes by its representatives' distance clipped at eps, min(d, eps) / eps, while the best
  // representative of the union (any member) may do better than d. Where d lies between 1 and
  // 2 m, the eps = 2 queue keys such a merge d / 2, the eps = 1 queue 1 (its largest key): the
  // eps = 1 queue tries it last, and if it turns out within 1 m it takes it after all; the
  // eps = 2 queue tried it earlier, when other merges of the same classes, beyond 1 m, led.
  // (Bubeneč: {132, 215} + {133} costs 0.982 m under 132, but 215 to 133 is 1.3 m apart.) So:
  // the classes both hold are the same, with the same representative, to the bit; the few
  // others differ, and both dictionaries hold the guarantee at 1 m.
  run_request("cut", {{"result", from}, {"eps", 1.0}, {"output", dir + "/cut1.gpkg"}});
  run_request("build", bubenec(1.0, "none", dir + "/fresh1.gpkg"));
  const classes cut = classes_of(dir + "/cut1.gpkg"), fresh = classes_of(dir + "/fresh1.gpkg");
  expect_guarantee(cut, 1.0);
  expect_guarantee(fresh, 1.0);
  std::size_t common = 0;
  for (const auto& [rep, members] : fresh.members) {
    const auto found = cut.members.find(rep);
    if (found == cut.members.end() || found->second != members) continue;
    ++common;
    for (const std::int64_t s : members) {
      EXPECT_EQ(cut.instance.at(s).error_m, fresh.instance.at(s).error_m) << s;
      EXPECT_EQ(cut.instance.at(s).rotation_deg, fresh.instance.at(s).rotation_deg) << s;
    }
  }
  EXPECT_GE(common, fresh.members.size() - 5) << "more classes differ than the clipped keys explain on this layer";
  EXPECT_LE(std::abs(static_cast<long>(cut.members.size()) - static_cast<long>(fresh.members.size())), 5L);
}

TEST_F(Cut, HonoursAWordsTarget) {
  const json report = run_request("cut", {{"result", from}, {"words", 300}, {"output", dir + "/w300.gpkg"}});
  const classes c = classes_of(dir + "/w300.gpkg");
  const double level = report["cut"]["eps"];
  // The target counts the tree's classes; a structure whose shapes every word refuses is a
  // word of its own beyond it, and reported so.
  const std::size_t own_words = report["dictionary"]["queue"]["shape_words"].get<std::size_t>();
  EXPECT_LE(c.members.size(), 300u + own_words);
  EXPECT_LE(own_words, 3u);
  EXPECT_EQ(report["dictionary"]["words"], c.members.size());
  expect_guarantee(c, level);
  // The smallest such level: just below it there are more than 300 words.
  const json below = run_request("cut", {{"result", from}, {"eps", std::nextafter(level, 0.0)}, {"output", dir + "/below.gpkg"}});
  EXPECT_GT(below["dictionary"]["words"].get<int>(), 300);
  // And a cut of the cut is the cut at that level.
  const json again = run_request("cut", {{"result", dir + "/w300.gpkg"}, {"eps", level}, {"output", dir + "/again.gpkg"}});
  EXPECT_EQ(classes_of(dir + "/again.gpkg").members, c.members);
  EXPECT_EQ(again["cut"]["from_eps"], level);
}

std::string error_of(const std::string& algorithm, const json& parameters) {
  try {
    run_request(algorithm, parameters);
  } catch (const error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST_F(Cut, RefusesWhatTheTreeCannotGive) {
  EXPECT_NE(error_of("cut", {{"result", from}, {"eps", 3.0}, {"output", dir + "/x.gpkg"}}).find("is above the eps of"), std::string::npos);
  EXPECT_NE(error_of("cut", {{"result", from}, {"words", 10}, {"output", dir + "/x.gpkg"}}).find("10 words cannot be reached"), std::string::npos);
  EXPECT_NE(error_of("cut", {{"result", from}, {"words", 10}, {"eps", 1.0}, {"output", dir + "/x.gpkg"}}).find("give only one of eps, words"),
            std::string::npos);
  EXPECT_NE(error_of("cut", {{"result", test::sample_data("bubenec.gpkg")}, {"eps", 1.0}, {"output", dir + "/x.gpkg"}}).find("is not a urbandict result"),
            std::string::npos);
  EXPECT_NE(error_of("cut", {{"result", from}, {"eps", 1.0}, {"output", from}}).find("is one of the inputs"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir + "/x.gpkg"));
}

TEST_F(Cut, RefusesChangedInputs) {
  // A build on a copy of the input, then the copy changed: the tree no longer holds.
  const std::string copy = dir + "/bubenec.gpkg", result = dir + "/on_copy.gpkg";
  fs::copy_file(test::sample_data("bubenec.gpkg"), copy, fs::copy_options::overwrite_existing);
  json p = bubenec(1.0, "none", result);
  p["parcels"] = copy;
  p["buildings"] = copy;
  run_request("build", p);
  {
    // A layer more: the parcels and buildings read the same, but the file is not the same bytes.
    GDALDataset* ds = GDALDataset::Open(copy.c_str(), GDAL_OF_VECTOR | GDAL_OF_UPDATE);
    ASSERT_NE(ds, nullptr);
    ASSERT_NE(ds->CreateLayer("note", nullptr, wkbNone, nullptr), nullptr);
    GDALClose(ds);
  }
  const std::string message = error_of("cut", {{"result", result}, {"eps", 0.5}, {"output", dir + "/y.gpkg"}});
  EXPECT_NE(message.find("has changed since"), std::string::npos) << message;
  EXPECT_FALSE(fs::exists(dir + "/y.gpkg"));
}

}  // namespace
}  // namespace urbandict
