// Faults during a build on real data: a cancel at every progress point, SIGKILL at many
// moments, a full disk and an output directory that cannot be written. In every case the
// target is absent or a complete GeoPackage, and a failure says what happened.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/mount.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>

#include <nlohmann/json.hpp>
#include <ogrsf_frmts.h>

#include "support/process.hpp"
#include "support/test_support.hpp"
#include "urbandict.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using urbandict::test::sample_data;
using urbandict::test::test_data;
using namespace std::chrono_literals;

std::vector<std::string> directory_entries(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// The layers a build writes, as algorithms.json declares them.
std::vector<std::string> build_layers() {
  std::ifstream in(std::string(URBANDICT_SCHEMAS) + "/algorithms.json");
  // Held in a variable: a range-for over a member of the temporary would read freed memory.
  const json declared = json::parse(in);
  for (const auto& a : declared["algorithms"])
    if (a["id"] == "build") return a["outputs"].get<std::vector<std::string>>();
  return {};
}

// Whether `path` is a complete build output: GDAL opens it, every layer is there and
// readable to its last feature, and the run table (written last) is not empty.
::testing::AssertionResult complete_output(const std::string& path) {
  GDALAllRegister();
  CPLPushErrorHandler(CPLQuietErrorHandler);
  GDALDataset* ds = GDALDataset::Open(path.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY);
  CPLPopErrorHandler();
  if (ds == nullptr) return ::testing::AssertionFailure() << path << " does not open as a GeoPackage";
  std::string missing;
  for (const auto& name : build_layers()) {
    OGRLayer* layer = ds->GetLayerByName(name.c_str());
    if (layer == nullptr) {
      missing += " " + name;
      continue;
    }
    GIntBig read = 0;
    for (auto& f : *layer) read += f ? 1 : 0;
    if (read != layer->GetFeatureCount()) missing += " " + name + "(unreadable)";
    if (name == "run" && read == 0) missing += " run(empty)";
  }
  GDALClose(ds);
  if (!missing.empty()) return ::testing::AssertionFailure() << path << " lacks layers:" << missing;
  return ::testing::AssertionSuccess();
}

// --------------------------------------------------------------------- cancel at every point

struct cancel_at {
  int calls = 0;
  int stop_at = 0;  // 0: never
};

int count_and_maybe_cancel(double, const char*, void* user_data) {
  auto* c = static_cast<cancel_at*>(user_data);
  ++c->calls;
  return c->stop_at != 0 && c->calls >= c->stop_at ? 0 : 1;
}

std::string small_build_request(const std::string& output) {
  // 20 real plots with every kind of geometry problem, and 20 buildings: every stage runs.
  return json({{"algorithm", "build"},
               {"parameters",
                {{"parcels", test_data("bad/geometry_problems.gpkg")}, {"buildings", sample_data("bubenec.gpkg")},
                 {"buildings_layer", "buildings"}, {"eps", 1.0}, {"lambda", 0.5}, {"output", output}}}})
      .dump();
}

TEST(Faults, CancelAtEveryProgressPointLeavesNothing) {
  const std::string dir = urbandict::test::scratch_dir("cancel");
  const std::string output = dir + "/city.gpkg";
  ud_context* ctx = nullptr;
  ASSERT_EQ(ud_context_new(&ctx), UD_OK);
  cancel_at counting;
  char* report = nullptr;
  ASSERT_EQ(ud_run(ctx, small_build_request(output).c_str(), &count_and_maybe_cancel, &counting, &report), UD_OK) << ud_errmsg(ctx);
  ud_free(report);
  ASSERT_TRUE(complete_output(output));
  const int points = counting.calls;
  ASSERT_GT(points, 5) << "too few progress points to test";
  fs::remove(output);
  // The parallel stages report as their chunks finish, so a run may call back a few times
  // more or less than the counted one: a cancel is tried at every call the run reaches.
  int cancelled = 0, fewer = 0;
  for (int n = 1; n <= points; ++n) {
    cancel_at stopping{0, n};
    report = reinterpret_cast<char*>(1);
    const int status = ud_run(ctx, small_build_request(output).c_str(), &count_and_maybe_cancel, &stopping, &report);
    if (status == UD_OK && stopping.calls < n) {  // this run ended before its n-th call
      ++fewer;
      ud_free(report);
      EXPECT_TRUE(complete_output(output));
      fs::remove(output);
      continue;
    }
    ++cancelled;
    EXPECT_EQ(status, UD_INTERRUPTED) << "cancelled at progress call " << n << " of " << points << ": " << ud_errmsg(ctx);
    EXPECT_EQ(report, nullptr);
    EXPECT_EQ(stopping.calls, n) << "the run went on calling back after a cancel at call " << n;
    EXPECT_NE(std::string(ud_errmsg(ctx)).find("cancelled and left no output"), std::string::npos) << ud_errmsg(ctx);
    EXPECT_TRUE(directory_entries(dir).empty()) << "cancel at call " << n << " of " << points << " left " << directory_entries(dir).front();
    if (status == UD_OK) fs::remove(output);
  }
  EXPECT_GE(cancelled, points / 2) << "most progress points must be reached";
  ud_context_free(ctx);
  RecordProperty("progress_points", points);
  std::printf("cancelled at %d progress points of %d (%d runs ended before their cancel point)\n", cancelled, points, fewer);
  fs::remove_all(dir);
}

// --------------------------------------------------------------------- SIGKILL mid-build

// The build of small_build_request() through the command line.
std::vector<std::string> small_build(const std::string& output, bool overwrite) {
  std::vector<std::string> argv = {URBANDICT_CLI, "build", "-q", "--parcels", test_data("bad/geometry_problems.gpkg"), "--buildings",
                                   sample_data("bubenec.gpkg"), "--buildings-layer", "buildings", "--eps", "1", "--lambda", "0.5", "-o", output};
  if (overwrite) argv.push_back("--overwrite");
  return argv;
}

TEST(Faults, SigkillLeavesTheTargetAbsentOrComplete) {
  const std::string dir = urbandict::test::scratch_dir("kill"), keep = urbandict::test::scratch_dir("kept");
  const std::string output = dir + "/city.gpkg", earlier = keep + "/city.gpkg";
  // How long a whole build takes here, to spread the kills over it; and the bytes of the two
  // complete outputs (the request, --overwrite included, is recorded in the run table).
  const auto whole = urbandict::test::run_bounded(small_build(output, false), 120s);
  ASSERT_TRUE(whole.exited && whole.exit_code == 0) << whole.err;
  ASSERT_TRUE(complete_output(output));
  const std::string fresh_bytes = urbandict::test::digest(output);
  fs::copy_file(output, earlier);
  ASSERT_EQ(urbandict::test::run_bounded(small_build(output, true), 120s).exit_code, 0);
  const std::string replaced_bytes = urbandict::test::digest(output);
  fs::remove(output);
  constexpr int moments = 10;
  int absent = 0, complete = 0;
  pid_t last_killed = 0;
  for (int i = 0; i < moments; ++i) {
    // The last two moments fall after the run would have finished.
    const auto at = std::chrono::duration<double>(whole.seconds * (i + 0.5) / (moments - 2));
    // Every other kill is of a run that replaces a complete earlier output (--overwrite).
    const bool replacing = i % 2 == 1;
    if (replacing) fs::copy_file(earlier, output);
    urbandict::test::child_process child(small_build(output, replacing));
    std::this_thread::sleep_for(at);
    last_killed = child.pid();
    ::kill(child.pid(), SIGKILL);
    const auto r = child.wait(30s);
    EXPECT_TRUE(r.signal == SIGKILL || (r.exited && r.exit_code == 0)) << "moment " << i << ": " << r.err;
    if (fs::exists(output)) {
      EXPECT_TRUE(complete_output(output)) << "killed at " << at.count() << " s";
      const std::string bytes = urbandict::test::digest(output);
      EXPECT_TRUE(bytes == fresh_bytes || (replacing && bytes == replaced_bytes)) << "killed at " << at.count() << " s: not the bytes of a whole run";
      ++complete;
    } else {
      EXPECT_FALSE(replacing) << "killed at " << at.count() << " s: the earlier complete output was lost";
      ++absent;
    }
    // A killed process cannot remove its temporary file; it is hidden (a dot name) and never
    // the target. The target goes for the next moment; what the killed runs left stays, for
    // the next run to the same target to remove.
    for (const auto& name : directory_entries(dir)) {
      if (name != "city.gpkg") { EXPECT_EQ(name.rfind(".city.gpkg.partial-", 0), 0u) << name; }
      if (name == "city.gpkg") fs::remove(dir + "/" + name);
    }
  }
  std::printf("SIGKILL at %d moments over a %.2f s build: %d left no target, %d a complete one\n", moments, whole.seconds, absent, complete);
  EXPECT_GT(absent, 0) << "no kill landed before the output was published: the moments are too late";
  // One run to completion removes every partial of a process that is gone (the killed runs',
  // and one planted under the last killed pid, now reaped) and keeps a live process's (this one's).
  const std::string dead = dir + "/.city.gpkg.partial-" + std::to_string(last_killed) + ".gpkg";
  const std::string live = ".city.gpkg.partial-" + std::to_string(::getpid()) + ".gpkg";
  std::ofstream(dead) << "left by a killed run";
  std::ofstream(dir + "/" + live) << "being written by a live run";
  ASSERT_EQ(urbandict::test::run_bounded(small_build(output, true), 120s).exit_code, 0);
  EXPECT_EQ(directory_entries(dir), (std::vector<std::string>{".city.gpkg.partial-" + std::to_string(::getpid()) + ".gpkg", "city.gpkg"}));
  EXPECT_EQ(urbandict::test::digest(output), replaced_bytes);
  fs::remove_all(dir);
  fs::remove_all(keep);
}

// --------------------------------------------------------------------- two runs, one new path

// Four builds started at once to one new path without --overwrite: exactly one exits 0, each
// other exits 1 saying the output exists, and the file is a complete output with the bytes of
// a whole run; no temporary file is left. The runs pass the check before the work together
// (they start together), so most lose at the publishing rename itself ("appeared while this
// run was working"): the existence check and the publish are one atomic step.
TEST(Faults, ConcurrentBuildsToOneNewPathOneWins) {
  const std::string dir = urbandict::test::scratch_dir("race");
  const std::string output = dir + "/city.gpkg";
  ASSERT_EQ(urbandict::test::run_bounded(small_build(output, false), 120s).exit_code, 0);
  const std::string whole_bytes = urbandict::test::digest(output);
  int lost_at_publish = 0;
  constexpr int rounds = 3, runs = 4;
  for (int round = 0; round < rounds; ++round) {
    fs::remove(output);
    std::vector<std::unique_ptr<urbandict::test::child_process>> children;
    for (int i = 0; i < runs; ++i) children.push_back(std::make_unique<urbandict::test::child_process>(small_build(output, false)));
    int won = 0;
    for (auto& child : children) {
      const auto r = child->wait(120s);
      ASSERT_TRUE(r.exited) << "signal " << r.signal;
      if (r.exit_code == 0) {
        ++won;
        continue;
      }
      EXPECT_EQ(r.exit_code, 1) << r.err;
      EXPECT_NE(r.err.find("output '" + output + "' exists"), std::string::npos) << r.err;
      if (r.err.find("appeared while this run was working") != std::string::npos) ++lost_at_publish;
    }
    EXPECT_EQ(won, 1) << "round " << round << ": exactly one run may publish a new path";
    EXPECT_TRUE(complete_output(output));
    EXPECT_EQ(urbandict::test::digest(output), whole_bytes) << "not the bytes of a whole run";
    EXPECT_EQ(directory_entries(dir), std::vector<std::string>{"city.gpkg"}) << "a temporary file was left";
  }
  std::printf("%d concurrent builds x %d rounds: %d lost at the publishing rename, the others at the check before the work\n", runs, rounds,
              lost_at_publish);
  RecordProperty("lost_at_publish", lost_at_publish);
  fs::remove_all(dir);
}

// --------------------------------------------------------------------- full disk, no permission

// A tmpfs mounted for one test, unmounted after; empty when mounting is not permitted.
class scratch_mount {
public:
  scratch_mount(unsigned long flags, const std::string& options) : m_dir(urbandict::test::scratch_dir("mnt")) {
    if (::mount("tmpfs", m_dir.c_str(), "tmpfs", flags, options.c_str()) == 0) m_mounted = true;
    else m_why = std::string("mounting a tmpfs (") + options + ") is not permitted here: " + std::strerror(errno);
  }
  ~scratch_mount() {
    if (m_mounted) ::umount(m_dir.c_str());
    std::error_code ec;
    fs::remove_all(m_dir, ec);
  }
  bool mounted() const { return m_mounted; }
  const std::string& why_not() const { return m_why; }
  const std::string& dir() const { return m_dir; }

private:
  std::string m_dir;
  bool m_mounted = false;
  std::string m_why;
};

TEST(Faults, FullDiskGivesAClearErrorAndNoPartialOutput) {
  scratch_mount disk(0, "size=2m");
  if (!disk.mounted()) GTEST_SKIP() << disk.why_not();
  // The output takes about 260 KiB. The disk is filled but for 32, 128 and 224 KiB, so that it
  // runs out while the file is created, while layers are written, and near the end.
  const std::string output = disk.dir() + "/city.gpkg";
  for (const std::uintmax_t free_kib : {32, 128, 224}) {
    fs::remove(disk.dir() + "/filler");
    {
      std::ofstream filler(disk.dir() + "/filler", std::ios::binary);
      const std::string block(4096, 'x');
      for (auto left = fs::space(disk.dir()).available; left > free_kib * 1024; left -= block.size()) filler << block;
    }
    const auto r = urbandict::test::run_bounded(small_build(output, false), 60s);
    ASSERT_TRUE(r.exited) << "signal " << r.signal;
    EXPECT_EQ(r.exit_code, 1) << free_kib << " KiB free: " << r.err;
    EXPECT_NE(r.err.find("city.gpkg"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("disk is full"), std::string::npos) << free_kib << " KiB free: " << r.err;
    EXPECT_EQ(directory_entries(disk.dir()), std::vector<std::string>{"filler"}) << "a partial output or temporary file was left";
  }
}

// Fills the disk mounted at `dir` but for `free_kib` KiB, with a file named "filler".
void fill_leaving(const std::string& dir, std::uintmax_t free_kib) {
  fs::remove(dir + "/filler");
  std::ofstream filler(dir + "/filler", std::ios::binary);
  const std::string block(4096, 'x');
  for (auto left = fs::space(dir).available; left > free_kib * 1024; left -= block.size()) filler << block;
}

// Every command and format on a full disk: the exports (GeoJSON, CSV, Shapefile, every layer;
// GDAL's drivers do not check their writes), the HTML report, build --html (room for the
// GeoPackage, on another disk, not for the page), cut and synthesize. Each exits 1 saying the disk is full,
// never "cannot rollback", and leaves nothing but the filler.
TEST(Faults, FullDiskFailsEveryCommandAndFormatClearly) {
  scratch_mount disk(0, "size=2m");
  if (!disk.mounted()) GTEST_SKIP() << disk.why_not();
  const std::string inputs = urbandict::test::scratch_dir("full-inputs"), result = inputs + "/city.gpkg";
  ASSERT_EQ(urbandict::test::run_bounded(small_build(result, false), 120s).exit_code, 0);
  const std::string cli = URBANDICT_CLI, out = disk.dir();
  struct fault_case {
    std::string what;
    std::vector<std::string> argv;
    std::vector<std::uintmax_t> free_kib;
  };
  std::vector<fault_case> cases;
  for (const char* format : {"geojson", "csv", "shapefile"}) {
    cases.push_back({std::string("export ") + format + " --layers all",
                     {cli, "export", "-q", "--result", result, "--format", format, "--layers", "all", "-o", out + "/layers"}, {16, 64, 160}});
  }
  cases.push_back({"export geojson", {cli, "export", "-q", "--result", result, "--format", "geojson", "-o", out + "/d.geojson"}, {8, 24}});
  cases.push_back({"report --html", {cli, "report", "-q", "--result", result, "--html", out + "/r.html"}, {8, 24}});
  // The GeoPackage on a disk with room, the page on the full one: the GeoPackage, complete,
  // must not be published without its page.
  const std::string roomy = urbandict::test::scratch_dir("full-roomy");
  auto build_html = small_build(roomy + "/city.gpkg", false);
  build_html.insert(build_html.end(), {"--html", out + "/city.html"});
  cases.push_back({"build --html", build_html, {8, 24}});
  cases.push_back({"cut", {cli, "cut", "-q", "--result", result, "--eps", "0.5", "-o", out + "/cut.gpkg"}, {32, 128, 224}});
  cases.push_back({"synthesize", {cli, "synthesize", "-q", "--result", result, "--parcels", sample_data("tenerife.gpkg"), "--parcels-layer", "parcels",
                                  "--eps", "2", "-o", out + "/synthetic.gpkg"}, {32, 96}});
  for (const auto& c : cases) {
    for (const auto free_kib : c.free_kib) {
      SCOPED_TRACE(c.what + ", " + std::to_string(free_kib) + " KiB free");
      fill_leaving(out, free_kib);
      const auto r = urbandict::test::run_bounded(c.argv, 60s);
      ASSERT_TRUE(r.exited) << "signal " << r.signal;
      EXPECT_EQ(r.exit_code, 1) << r.err;
      EXPECT_TRUE(r.err.find("disk full") != std::string::npos || r.err.find("disk is full") != std::string::npos) << r.err;
      EXPECT_EQ(r.err.find("cannot rollback"), std::string::npos) << r.err;
      EXPECT_EQ(directory_entries(out), std::vector<std::string>{"filler"}) << "an output or temporary file was left";
      EXPECT_TRUE(directory_entries(roomy).empty()) << "the GeoPackage was published without its page";
      for (const auto& name : directory_entries(out))
        if (name != "filler") fs::remove_all(out + "/" + name);
    }
  }
  fs::remove_all(inputs);
  fs::remove_all(roomy);
}

// A merge whose work directory fills while it spills its pairs: it exits 1 naming the file,
// publishes no output, and takes the pairs' files it wrote with it (the work directory is the
// user's), leaving the partitions' files to merge again.
TEST(Faults, FullWorkDirectoryStopsTheMergeAndLeavesThePartitionsAlone) {
  scratch_mount disk(0, "size=2m");
  if (!disk.mounted()) GTEST_SKIP() << disk.why_not();
  const std::string built = urbandict::test::scratch_dir("full-work-built"), roomy = urbandict::test::scratch_dir("full-work-out");
  const std::string cli = URBANDICT_CLI, bubenec = sample_data("bubenec.gpkg");
  auto build = [&](const std::string& work_dir, const std::string& step) {
    return std::vector<std::string>{cli, "build", "-q", "--parcels", bubenec, "--parcels-layer", "plots", "--buildings", bubenec, "--buildings-layer",
                                    "buildings", "--eps", "1", "--partition-size", "100", "--work-dir", work_dir, "--partition-step", step,
                                    "-o", roomy + "/city.gpkg", "--overwrite"};
  };
  // The partitions built with room, into a work directory kept after the build.
  const auto all = urbandict::test::run_bounded(build(built, "all"), 120s);
  ASSERT_TRUE(all.exited && all.exit_code == 0) << all.err;
  fs::remove(roomy + "/city.gpkg");
  const std::vector<std::string> partitions = directory_entries(built);
  ASSERT_GE(partitions.size(), 8u);
  for (const auto& name : partitions) fs::copy_file(built + "/" + name, disk.dir() + "/" + name);
  std::vector<std::string> expected = partitions;
  expected.push_back("filler");
  std::sort(expected.begin(), expected.end());
  for (const std::uintmax_t free_kib : {0, 4, 8}) {
    SCOPED_TRACE(std::to_string(free_kib) + " KiB free");
    fill_leaving(disk.dir(), free_kib);
    const auto r = urbandict::test::run_bounded(build(disk.dir(), "merge"), 120s);
    ASSERT_TRUE(r.exited) << "signal " << r.signal;
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("cannot write the work file '" + disk.dir() + "/partition-"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("No space left on device"), std::string::npos) << r.err;
    EXPECT_EQ(directory_entries(disk.dir()), expected) << "a pairs file was left in the work directory";
    EXPECT_TRUE(directory_entries(roomy).empty()) << "an output was published";
  }
  // With room again, the same partitions merge.
  fs::remove(disk.dir() + "/filler");
  const auto merged = urbandict::test::run_bounded(build(disk.dir(), "merge"), 120s);
  EXPECT_EQ(merged.exit_code, 0) << merged.err;
  EXPECT_EQ(directory_entries(disk.dir()), partitions);
  fs::remove_all(built);
  fs::remove_all(roomy);
}

TEST(Faults, ReadOnlyOutputDirectoryGivesAClearError) {
  scratch_mount disk(MS_RDONLY, "size=1m");
  if (!disk.mounted()) GTEST_SKIP() << disk.why_not();
  const auto r = urbandict::test::run_bounded(small_build(disk.dir() + "/city.gpkg", false), 60s);
  ASSERT_TRUE(r.exited) << "signal " << r.signal;
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("the directory '" + disk.dir() + "' is on a read-only file system"), std::string::npos) << r.err;
  EXPECT_TRUE(directory_entries(disk.dir()).empty());
}

TEST(Faults, DirectoryWithoutWritePermissionGivesAClearError) {
  // Root ignores permission bits, so the CLI runs as nobody (setpriv, util-linux).
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to run the CLI as another user";
  if (!fs::exists("/usr/bin/setpriv")) GTEST_SKIP() << "setpriv (util-linux) is not installed";
  // Everything on the way to the CLI and the inputs must be readable by nobody.
  for (const std::string& path : {std::string(URBANDICT_CLI), sample_data("bubenec.gpkg")}) {
    const auto r = urbandict::test::run_bounded({"/usr/bin/setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", "/usr/bin/test", "-r", path}, 10s);
    if (r.exit_code != 0) GTEST_SKIP() << path << " is not readable by nobody here";
  }
  const std::string dir = urbandict::test::scratch_dir("ro");
  fs::permissions(dir, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
  auto argv = small_build(dir + "/city.gpkg", false);
  argv.insert(argv.begin(), {"/usr/bin/setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"});
  const auto r = urbandict::test::run_bounded(argv, 60s);
  ASSERT_TRUE(r.exited) << "signal " << r.signal;
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("no permission to write in '" + dir + "'"), std::string::npos) << r.err;
  EXPECT_TRUE(directory_entries(dir).empty());
  fs::remove_all(dir);
}

}  // namespace
