// The build in partitions (build --partition-size) through the whole run, on real files: a
// diverse city of stretched and sheared copies of the Bubenec plots, split into several
// partitions, against the same city built whole. Every structure in exactly one instance,
// every error within eps and confirmed on the shapes as an independent checker casts its rays,
// one class tree holding every structure once, a cut of the result, the words within 2 % of
// the whole build's, the inputs' rejections counted once, and bit-identical reruns.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <set>

#include <nlohmann/json.hpp>
#include <ogrsf_frmts.h>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "core/progress.hpp"
#include "run/run.hpp"
#include "support/ray_check.hpp"
#include "support/test_support.hpp"

namespace urbandict {
namespace {

using nlohmann::json;

json run_request(const std::string& algorithm, json parameters) {
  parameters["overwrite"] = true;
  return json::parse(run::execute(json({{"algorithm", algorithm}, {"parameters", parameters}}).dump(), progress()));
}

struct partitioned_city : ::testing::Test {
  static void SetUpTestSuite() {
    dir = test::scratch_dir("partitioned");
    city = test::tiled_bubenec(dir, 5, 0.15);  // 5 x 406 plots, no two alike
    whole = run_request("build", {{"parcels", city}, {"parcels_layer", "plots"}, {"eps", eps}, {"output", dir + "/whole.gpkg"}});
    parts = run_request("build", {{"parcels", city}, {"parcels_layer", "plots"}, {"eps", eps}, {"partition_size", 400}, {"output", dir + "/parts.gpkg"}});
  }
  static inline std::string dir, city;
  static inline json whole, parts;
  static constexpr double eps = 1.0;
};

TEST_F(partitioned_city, SplitsIntoSeveralPartitionsOfAtMostTheSize) {
  ASSERT_TRUE(parts.contains("partitions")) << parts.dump(2);
  EXPECT_GE(parts["partitions"]["count"].get<int>(), 5);
  for (const auto& size : parts["partitions"]["size"]) {
    EXPECT_LE(size.get<int>(), 400);
    EXPECT_GE(size.get<int>(), 200);
  }
}

TEST_F(partitioned_city, EveryStructureIsInExactlyOneInstanceWithinEpsOnItsShapes) {
  const auto structures = test::read_layer_rows(dir + "/parts.gpkg", "structures");
  const auto instances = test::read_layer_rows(dir + "/parts.gpkg", "instances");
  EXPECT_EQ(structures.size(), whole["structures"]["count"].get<std::size_t>());
  EXPECT_EQ(instances.size(), structures.size());
  std::set<std::int64_t> ids, fids;
  for (const auto& inst : instances) {
    EXPECT_TRUE(ids.insert(static_cast<std::int64_t>(inst.number.at("structure_id"))).second);
    EXPECT_TRUE(fids.insert(static_cast<std::int64_t>(inst.number.at("parcel_fid"))).second);
  }
  EXPECT_EQ(*ids.begin(), 1);
  EXPECT_EQ(*ids.rbegin(), static_cast<std::int64_t>(structures.size()));
  double worst_excess = -1;
  EXPECT_EQ(test::expect_errors_confirmed_on_rays(city, dir + "/parts.gpkg", eps, worst_excess), structures.size());
  EXPECT_LE(parts["dictionary"]["error"]["max"].get<double>(), eps);
}

TEST_F(partitioned_city, TakesWordsWithinTwoPercentOfTheWholeBuild) {
  const auto words = parts["dictionary"]["words"].get<double>(), whole_words = whole["dictionary"]["words"].get<double>();
  std::cout << "words: partitioned " << words << ", whole " << whole_words << ", candidates " << parts["partitions"]["candidate_words"] << "\n";
  EXPECT_LE(words, 1.02 * whole_words);
  EXPECT_EQ(test::read_layer_rows(dir + "/parts.gpkg", "dictionary").size(), static_cast<std::size_t>(words));
  // Every word's members are its instances.
  std::map<std::int64_t, std::int64_t> members;
  for (const auto& inst : test::read_layer_rows(dir + "/parts.gpkg", "instances")) ++members[static_cast<std::int64_t>(inst.number.at("word_id"))];
  for (const auto& w : test::read_layer_rows(dir + "/parts.gpkg", "dictionary"))
    EXPECT_EQ(members[static_cast<std::int64_t>(w.number.at("word_id"))], static_cast<std::int64_t>(w.number.at("member_count")));
  // IoU does not fall much below the whole build's.
  EXPECT_GE(parts["dictionary"]["iou"]["area_weighted_mean"].get<double>(), whole["dictionary"]["iou"]["area_weighted_mean"].get<double>() - 0.01);
}

// The clusters grow across the partitions' borders as a build of the whole layer grows them:
// the same clusters (numbered alike, by their lowest structure), so a word the two builds share
// stands in the same cluster, of the same structures and radius.
TEST_F(partitioned_city, JoinsClustersAcrossTheBordersAsTheWholeBuild) {
  EXPECT_GT(parts["dictionary"]["partitions"]["border_edges"].get<int>(), 0);
  EXPECT_EQ(parts["dictionary"]["word_sites"]["clusters"], whole["dictionary"]["word_sites"]["clusters"]);
  std::map<std::int64_t, std::map<std::string, double>> whole_site, parts_site;
  for (const auto& c : test::read_layer_rows(dir + "/whole.gpkg", "clusters")) whole_site[static_cast<std::int64_t>(c.number.at("cluster_id"))] = c.number;
  for (const auto& c : test::read_layer_rows(dir + "/parts.gpkg", "clusters")) parts_site[static_cast<std::int64_t>(c.number.at("cluster_id"))] = c.number;
  std::map<std::int64_t, std::int64_t> whole_cluster_of;  // word's structure id -> its cluster
  for (const auto& w : test::read_layer_rows(dir + "/whole.gpkg", "dictionary"))
    whole_cluster_of[static_cast<std::int64_t>(w.number.at("structure_id"))] = static_cast<std::int64_t>(w.number.at("cluster_id"));
  std::size_t shared = 0;
  for (const auto& w : test::read_layer_rows(dir + "/parts.gpkg", "dictionary")) {
    const auto id = static_cast<std::int64_t>(w.number.at("structure_id")), cluster = static_cast<std::int64_t>(w.number.at("cluster_id"));
    ASSERT_TRUE(parts_site.count(cluster)) << "word " << w.number.at("word_id") << " stands in cluster " << cluster << ", not a row of clusters";
    const auto found = whole_cluster_of.find(id);
    if (found == whole_cluster_of.end()) continue;
    ++shared;
    EXPECT_EQ(found->second, cluster) << "structure " << id;
    const auto& mine = parts_site[cluster];
    const auto& theirs = whole_site.at(found->second);
    EXPECT_EQ(mine.at("structure_count"), theirs.at("structure_count")) << "cluster " << cluster;
    EXPECT_NEAR(mine.at("radius_m"), theirs.at("radius_m"), 1e-3) << "cluster " << cluster;
  }
  EXPECT_GT(shared, 100u);
}

TEST_F(partitioned_city, HoldsOneClassTreeWithEveryStructureALeafOnce) {
  const auto tree = test::read_layer_rows(dir + "/parts.gpkg", "class_tree");
  const std::size_t n = whole["structures"]["count"].get<std::size_t>();
  std::set<std::int64_t> nodes;
  for (const auto& t : tree) EXPECT_TRUE(nodes.insert(static_cast<std::int64_t>(t.number.at("node"))).second);
  ASSERT_GE(nodes.size(), n);
  EXPECT_EQ(*nodes.begin(), 1);
  EXPECT_EQ(*nodes.rbegin(), static_cast<std::int64_t>(nodes.size()));  // numbered 1..nodes, no gap
  for (const auto& t : tree) {
    const auto parent = t.number.find("parent");
    if (parent == t.number.end()) continue;  // a root
    EXPECT_TRUE(nodes.count(static_cast<std::int64_t>(parent->second))) << "node " << t.number.at("node");
    EXPECT_GT(parent->second, t.number.at("node"));
  }
}

TEST_F(partitioned_city, CutsLikeAnyBuild) {
  const json cut = run_request("cut", {{"result", dir + "/parts.gpkg"}, {"eps", 0.5}, {"output", dir + "/cut.gpkg"}});
  const auto instances = test::read_layer_rows(dir + "/cut.gpkg", "instances");
  EXPECT_EQ(instances.size(), whole["structures"]["count"].get<std::size_t>());
  for (const auto& inst : instances) EXPECT_LE(inst.number.at("error_m"), 0.5);
  EXPECT_GE(cut["dictionary"]["words"].get<int>(), parts["dictionary"]["words"].get<int>());
}

TEST_F(partitioned_city, IsTheSameBytesTwice) {
  const std::string first = test::digest(dir + "/parts.gpkg");
  run_request("build", {{"parcels", city}, {"parcels_layer", "plots"}, {"eps", eps}, {"partition_size", 400}, {"output", dir + "/parts.gpkg"}});
  EXPECT_EQ(first, test::digest(dir + "/parts.gpkg"));
}

// On one machine the partitions are built as many at once as the run has threads; each
// partition's files are the same whichever thread built it and when, so one thread gives the
// same bytes.
TEST_F(partitioned_city, IsTheSameBytesOnOneThreadAsOnSeveral) {
  const std::string several = test::digest(dir + "/parts.gpkg");
  {
    const scoped_thread_cap one_thread(1);
    run_request("build", {{"parcels", city}, {"parcels_layer", "plots"}, {"eps", eps}, {"partition_size", 400}, {"output", dir + "/parts.gpkg"}});
  }
  EXPECT_EQ(several, test::digest(dir + "/parts.gpkg"));
}

// A cancel while partitions are built on several threads stops them all and leaves no output.
TEST_F(partitioned_city, StopsEveryPartitionOnACancelAndLeavesNoOutput) {
  const std::string output = dir + "/cancelled.gpkg";
  // Cancelled a third of the way in, while the partitions are built (the first 60 % of the
  // build's span): the message then says which partition's stage the run's thread is in.
  std::string cancelled_at;
  const progress cancel_soon(
      [](double complete, const char* message, void* user) {
        if (complete < 0.3) return 1;
        *static_cast<std::string*>(user) = message;
        return 0;
      },
      &cancelled_at, nullptr);
  json parameters = {{"parcels", city}, {"parcels_layer", "plots"}, {"eps", eps}, {"partition_size", 400}, {"output", output}};
  EXPECT_THROW(run::execute(json({{"algorithm", "build"}, {"parameters", parameters}}).dump(), cancel_soon), interrupted);
  EXPECT_FALSE(cancelled_at.empty());
  EXPECT_EQ(cancelled_at.find("merg"), std::string::npos) << cancelled_at;
  EXPECT_FALSE(std::filesystem::exists(output));
}

// The steps a distributed build runs, one at a time: the plan, each partition into a work
// directory, then the merge, which writes what the build in one run writes; a merge with other
// parameters than its partitions' refuses them, naming the file, and writes nothing.
TEST_F(partitioned_city, StepByStepIsTheSameAndAMergeRefusesAnotherBuildsPartitions) {
  const std::string work = dir + "/work";
  std::filesystem::create_directories(work);
  json base = {{"parcels", city}, {"parcels_layer", "plots"}, {"eps", eps}, {"partition_size", 400}, {"work_dir", work}, {"output", dir + "/steps.gpkg"}};
  json plan = base;
  plan["partition_step"] = "plan";
  const json planned = run_request("build", plan);
  const int count = planned["partitions"]["count"];
  EXPECT_EQ(count, parts["partitions"]["count"].get<int>());
  // The plan step leaves its plan in the work directory, and every partition step reads it.
  EXPECT_TRUE(std::filesystem::exists(work + "/plan.cbor"));
  EXPECT_EQ(planned["partitions"]["plan"]["read"], false);
  for (int p = count - 1; p >= 0; --p) {  // in any order
    json one = base;
    one["partition_step"] = "partition";
    one["partition_index"] = p;
    const json built = run_request("build", one);
    EXPECT_EQ(built["partition"]["index"], p);
    EXPECT_EQ(built["partitions"]["plan"]["read"], true) << p;
    EXPECT_EQ(built["partitions"]["size"], planned["partitions"]["size"]);
  }
  // Another build's steps do not take this plan: partitions of another size are planned anew.
  json smaller = base;
  smaller["partition_step"] = "plan";
  smaller["partition_size"] = 250;
  json smaller_partition = smaller;
  smaller_partition["partition_step"] = "partition";
  smaller_partition["partition_index"] = 0;
  smaller_partition["work_dir"] = dir + "/work-smaller";
  std::filesystem::create_directories(dir + "/work-smaller");
  std::filesystem::copy_file(work + "/plan.cbor", dir + "/work-smaller/plan.cbor");
  const json replanned = run_request("build", smaller_partition);
  EXPECT_EQ(replanned["partitions"]["plan"]["read"], false);
  EXPECT_GT(replanned["partitions"]["count"].get<int>(), count);
  json other = base;
  other["partition_step"] = "merge";
  other["eps"] = 2.0;
  other["output"] = dir + "/other.gpkg";
  try {
    run_request("build", other);
    ADD_FAILURE() << "a merge at another eps took the partitions";
  } catch (const error& e) {
    EXPECT_NE(std::string(e.what()).find("built from other inputs or parameters"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir + "/other.gpkg"));
  json merge = base;
  merge["partition_step"] = "merge";
  run_request("build", merge);
  for (const char* layer : {"structures", "instances", "dictionary", "class_tree", "steps", "clusters"})
    EXPECT_EQ(test::read_layer_rows(dir + "/steps.gpkg", layer).size(), test::read_layer_rows(dir + "/parts.gpkg", layer).size()) << layer;
  // Field by field and geometry by geometry, the dictionary and the instances are the one run's.
  for (const char* layer : {"dictionary", "instances"}) {
    const auto steps = test::read_layer_rows(dir + "/steps.gpkg", layer), one_run = test::read_layer_rows(dir + "/parts.gpkg", layer);
    ASSERT_EQ(steps.size(), one_run.size()) << layer;
    for (std::size_t i = 0; i < steps.size(); ++i) {
      EXPECT_EQ(steps[i].number, one_run[i].number) << layer << " " << i;
      EXPECT_EQ(steps[i].text, one_run[i].text) << layer << " " << i;
      EXPECT_TRUE(steps[i].geometry->Equals(one_run[i].geometry.get())) << layer << " " << i;
    }
  }
}

// A work directory that is not there is said before anything is read, not at the first file.
TEST_F(partitioned_city, AMissingWorkDirectoryIsSaidFirst) {
  json plan = {{"parcels", city}, {"parcels_layer", "plots"}, {"eps", eps}, {"partition_size", 400}, {"work_dir", dir + "/no-such-folder"},
               {"partition_step", "plan"}, {"output", dir + "/never.gpkg"}};
  try {
    run_request("build", plan);
    ADD_FAILURE() << "a plan into a missing work directory ran";
  } catch (const error& e) {
    EXPECT_EQ(e.code(), status::bad_request);
    EXPECT_NE(std::string(e.what()).find("no-such-folder' is not a folder"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir + "/no-such-folder"));
}

// A plan whose input has changed since (its size or modification time) is planned anew, not
// taken: its owners by FID would be another layer's.
TEST_F(partitioned_city, APlanOfAnInputThatChangedIsNotTaken) {
  const std::string work = dir + "/work-changed";
  std::filesystem::create_directories(work);
  const std::string copy = dir + "/city-copy.gpkg";
  std::filesystem::copy_file(city, copy, std::filesystem::copy_options::overwrite_existing);
  json base = {{"parcels", copy}, {"parcels_layer", "plots"}, {"eps", eps}, {"partition_size", 400}, {"work_dir", work}, {"output", dir + "/changed.gpkg"}};
  json plan = base;
  plan["partition_step"] = "plan";
  run_request("build", plan);
  json one = base;
  one["partition_step"] = "partition";
  one["partition_index"] = 0;
  EXPECT_EQ(run_request("build", one)["partitions"]["plan"]["read"], true);
  const auto before = std::filesystem::last_write_time(copy);
  std::filesystem::last_write_time(copy, before + std::chrono::seconds(5));
  EXPECT_EQ(run_request("build", one)["partitions"]["plan"]["read"], false);
}

// Bad features are rejected once, by the partition that owns them, as the whole build rejects them.
TEST(Partitioned, RejectsEachBadFeatureOnceAsTheWholeBuildDoes) {
  const std::string dir = test::scratch_dir("partitioned-rejected");
  const std::string tenerife = test::test_data("tenerife_parcels.fgb");
  const json whole = run_request("build", {{"parcels", tenerife}, {"eps", 1.0}, {"output", dir + "/whole.gpkg"}});
  const json parts = run_request("build", {{"parcels", tenerife}, {"eps", 1.0}, {"partition_size", 40}, {"output", dir + "/parts.gpkg"}});
  EXPECT_GT(parts["partitions"]["count"].get<int>(), 1);
  EXPECT_EQ(parts["rejected"]["count"], whole["rejected"]["count"]);
  EXPECT_EQ(parts["rejected"]["by_reason"], whole["rejected"]["by_reason"]);
  EXPECT_EQ(parts["structures"]["count"], whole["structures"]["count"]);
  EXPECT_EQ(parts["inputs"]["parcels"]["accepted"], whole["inputs"]["parcels"]["accepted"]);
  EXPECT_EQ(parts["inputs"]["parcels"]["features"], whole["inputs"]["parcels"]["features"]);
  EXPECT_EQ(test::read_layer_rows(dir + "/parts.gpkg", "rejected").size(), test::read_layer_rows(dir + "/whole.gpkg", "rejected").size());
}

}  // namespace
}  // namespace urbandict
