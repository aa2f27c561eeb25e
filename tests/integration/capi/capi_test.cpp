// The C ABI as a host uses it: contexts, errors, reports, progress and cancellation.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "support/test_support.hpp"
#include "urbandict.h"

namespace {

std::string bubenec_request(const std::string& algorithm, const std::string& output = "") {
  nlohmann::json p = {{"parcels", urbandict::test::sample_data("bubenec.gpkg")}, {"parcels_layer", "plots"},
                      {"buildings", urbandict::test::sample_data("bubenec.gpkg")}, {"buildings_layer", "buildings"}};
  if (!output.empty()) {
    p["output"] = output;
    p["eps"] = 1.0;
  }
  return nlohmann::json({{"algorithm", algorithm}, {"parameters", p}}).dump();
}

TEST(CApi, NullHandlesAreHarmless) {
  EXPECT_EQ(ud_context_new(nullptr), UD_MISUSE);
  ud_context_free(nullptr);
  ud_free(nullptr);
  EXPECT_STRNE(ud_errmsg(nullptr), "");
  EXPECT_EQ(ud_errcode(nullptr), UD_MISUSE);
  EXPECT_EQ(ud_cancel(nullptr), UD_MISUSE);
  EXPECT_EQ(ud_set_log_callback(nullptr, nullptr, nullptr), UD_MISUSE);
  EXPECT_EQ(ud_set_threads(nullptr, 1), UD_MISUSE);
  EXPECT_EQ(ud_check_request(nullptr, "{}"), UD_MISUSE);
  char* out = reinterpret_cast<char*>(1);
  EXPECT_EQ(ud_run(nullptr, "{}", nullptr, nullptr, &out), UD_MISUSE);
  EXPECT_EQ(out, nullptr);
  EXPECT_STREQ(ud_errstr(UD_INTERRUPTED), "user interrupt");
}

TEST(CApi, InspectReportsAndErrorsNameTheProblem) {
  ud_context* ctx = nullptr;
  ASSERT_EQ(ud_context_new(&ctx), UD_OK);
  char* report = nullptr;
  ASSERT_EQ(ud_run(ctx, bubenec_request("inspect").c_str(), nullptr, nullptr, &report), UD_OK) << ud_errmsg(ctx);
  const auto parsed = nlohmann::json::parse(report);
  ud_free(report);
  EXPECT_EQ(parsed["structures"]["count"], 406);
  EXPECT_EQ(parsed["inputs"]["parcels"]["crs"]["authority"], "EPSG:3857");
  EXPECT_STREQ(ud_errmsg(ctx), "");

  EXPECT_EQ(ud_run(ctx, R"({"algorithm":"inspect","parameters":{"parcels":"/nowhere/x.gpkg"}})", nullptr, nullptr, &report), UD_INPUT_OPEN);
  EXPECT_EQ(report, nullptr);
  EXPECT_NE(std::string(ud_errmsg(ctx)).find("'/nowhere/x.gpkg' does not exist"), std::string::npos) << ud_errmsg(ctx);
  EXPECT_EQ(ud_errcode(ctx), UD_INPUT_OPEN);
  EXPECT_EQ(ud_run(ctx, "{\"algorithm\":", nullptr, nullptr, &report), UD_BAD_REQUEST);
  ud_context_free(ctx);
}

struct progress_log {
  int calls = 0;
  double last = -1;
  bool monotonic = true;
  double cancel_at = 2.0;
};

int record(double complete, const char*, void* data) {
  auto* log = static_cast<progress_log*>(data);
  ++log->calls;
  log->monotonic = log->monotonic && complete >= log->last;
  log->last = complete;
  return complete >= log->cancel_at ? 0 : 1;
}

TEST(CApi, ProgressRunsToOneAndCancelLeavesNoOutput) {
  const std::string dir = urbandict::test::scratch_dir("capi");
  ud_context* ctx = nullptr;
  ASSERT_EQ(ud_context_new(&ctx), UD_OK);
  progress_log log;
  char* report = nullptr;
  ASSERT_EQ(ud_run(ctx, bubenec_request("build", dir + "/a.gpkg").c_str(), &record, &log, &report), UD_OK) << ud_errmsg(ctx);
  ud_free(report);
  EXPECT_TRUE(log.monotonic);
  EXPECT_DOUBLE_EQ(log.last, 1.0);
  EXPECT_GT(log.calls, 3);
  EXPECT_TRUE(std::filesystem::exists(dir + "/a.gpkg"));

  for (double at : {0.0, 0.3, 0.85, 0.95, 0.999}) {
    progress_log cancelling;
    cancelling.cancel_at = at;
    const std::string target = dir + "/cancelled.gpkg";
    EXPECT_EQ(ud_run(ctx, bubenec_request("build", target).c_str(), &record, &cancelling, &report), UD_INTERRUPTED) << at;
    EXPECT_NE(std::string(ud_errmsg(ctx)).find("user interrupt"), std::string::npos);
    EXPECT_FALSE(std::filesystem::exists(target)) << at;
  }
  // Only a.gpkg remains: no temporary files were left behind.
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1u);
  ud_context_free(ctx);
  std::filesystem::remove_all(dir);
}

TEST(CApi, CancelFromAnotherThread) {
  const std::string dir = urbandict::test::scratch_dir("cancel");
  ud_context* ctx = nullptr;
  ASSERT_EQ(ud_context_new(&ctx), UD_OK);
  std::atomic<bool> started{false};
  auto note_start = [](double, const char*, void* data) -> int {
    static_cast<std::atomic<bool>*>(data)->store(true);
    return 1;
  };
  std::thread canceller([&] {
    while (!started.load()) std::this_thread::yield();
    ud_cancel(ctx);
  });
  char* report = nullptr;
  const int rc = ud_run(ctx, bubenec_request("build", dir + "/t.gpkg").c_str(), note_start, &started, &report);
  canceller.join();
  EXPECT_EQ(rc, UD_INTERRUPTED) << ud_errmsg(ctx);
  EXPECT_FALSE(std::filesystem::exists(dir + "/t.gpkg"));
  // The flag is cleared by the next run, which completes.
  EXPECT_EQ(ud_run(ctx, bubenec_request("inspect").c_str(), nullptr, nullptr, &report), UD_OK);
  ud_free(report);
  ud_context_free(ctx);
  std::filesystem::remove_all(dir);
}

// A report without its "timing" members, the only ones that differ between identical runs.
std::string without_timings(const char* report) {
  nlohmann::json parsed = nlohmann::json::parse(report);
  std::vector<nlohmann::json*> pending{&parsed};
  while (!pending.empty()) {
    nlohmann::json* node = pending.back();
    pending.pop_back();
    if (node->is_object()) node->erase("timing");
    if (node->is_structured())
      for (auto& child : *node) pending.push_back(&child);
  }
  return parsed.dump();
}

// What one host thread does: on its own context, a build (written to `output`) and a k-nearest
// search, returning both reports. Errors come back as the report text so that they compare.
std::vector<std::string> one_host_job(const std::string& source, const std::string& parcels_layer,
                                      const std::string& output) {
  std::vector<std::string> reports;
  ud_context* ctx = nullptr;
  if (ud_context_new(&ctx) != UD_OK) return {"ud_context_new failed"};
  const nlohmann::json input = {{"parcels", source}, {"parcels_layer", parcels_layer}};
  nlohmann::json build = {{"algorithm", "build"}, {"parameters", input}};
  build["parameters"]["eps"] = 1.0;
  build["parameters"]["output"] = output;
  nlohmann::json knn = {{"algorithm", "neighbours"}, {"parameters", input}};
  knn["parameters"]["fid"] = 1;
  knn["parameters"]["k"] = 8;
  for (const auto& request : {build, knn}) {
    char* report = nullptr;
    const int rc = ud_run(ctx, request.dump().c_str(), nullptr, nullptr, &report);
    reports.push_back(rc == UD_OK ? without_timings(report) : "status " + std::to_string(rc) + ": " + ud_errmsg(ctx));
    ud_free(report);
  }
  ud_context_free(ctx);
  return reports;
}

TEST(CApi, TwoThreadsTwoContextsGiveTheSequentialResults) {
  // Each job writes to the same path in both modes (the sequential file is digested, then
  // removed), so the reports and the GeoPackages must be equal byte for byte.
  const std::string dir = urbandict::test::scratch_dir("threads");
  const std::string bubenec = urbandict::test::sample_data("bubenec.gpkg");
  const std::string tenerife = urbandict::test::sample_data("tenerife.gpkg");
  const std::string out_a = dir + "/a.gpkg";
  const std::string out_b = dir + "/b.gpkg";

  const auto seq_a = one_host_job(bubenec, "plots", out_a);
  const auto seq_b = one_host_job(tenerife, "parcels", out_b);
  ASSERT_EQ(seq_a.size(), 2u);
  ASSERT_EQ(seq_a[0].rfind("status", 0), std::string::npos) << seq_a[0];
  ASSERT_EQ(seq_a[1].rfind("status", 0), std::string::npos) << seq_a[1];
  ASSERT_EQ(seq_b[0].rfind("status", 0), std::string::npos) << seq_b[0];
  ASSERT_EQ(seq_b[1].rfind("status", 0), std::string::npos) << seq_b[1];
  const std::string digest_a = urbandict::test::digest(out_a);
  const std::string digest_b = urbandict::test::digest(out_b);

  // Several rounds: a race that corrupts a result need not show on the first.
  for (int round = 0; round < 3; ++round) {
    std::filesystem::remove(out_a);
    std::filesystem::remove(out_b);
    std::vector<std::string> par_a;
    std::vector<std::string> par_b;
    std::thread ta([&] { par_a = one_host_job(bubenec, "plots", out_a); });
    std::thread tb([&] { par_b = one_host_job(tenerife, "parcels", out_b); });
    ta.join();
    tb.join();
    EXPECT_EQ(par_a, seq_a) << "round " << round;
    EXPECT_EQ(par_b, seq_b) << "round " << round;
    EXPECT_EQ(urbandict::test::digest(out_a), digest_a) << "round " << round;
    EXPECT_EQ(urbandict::test::digest(out_b), digest_b) << "round " << round;
  }
  std::filesystem::remove_all(dir);
}

TEST(CApi, CancelBeforeTheRunCancelsItAndOnlyIt) {
  const std::string dir = urbandict::test::scratch_dir("precancel");
  ud_context* ctx = nullptr;
  ASSERT_EQ(ud_context_new(&ctx), UD_OK);
  progress_log log;
  char* report = reinterpret_cast<char*>(1);
  ASSERT_EQ(ud_cancel(ctx), UD_OK);
  EXPECT_EQ(ud_run(ctx, bubenec_request("build", dir + "/first.gpkg").c_str(), &record, &log, &report), UD_INTERRUPTED);
  EXPECT_EQ(report, nullptr);
  EXPECT_NE(std::string(ud_errmsg(ctx)).find("user interrupt"), std::string::npos) << ud_errmsg(ctx);
  EXPECT_EQ(log.calls, 0);  // stopped before it began
  EXPECT_FALSE(std::filesystem::exists(dir + "/first.gpkg"));
  EXPECT_TRUE(std::filesystem::is_empty(dir));
  // The cancel was for that run: the next one runs to the end.
  ASSERT_EQ(ud_run(ctx, bubenec_request("build", dir + "/second.gpkg").c_str(), &record, &log, &report), UD_OK) << ud_errmsg(ctx);
  ud_free(report);
  EXPECT_DOUBLE_EQ(log.last, 1.0);
  EXPECT_TRUE(std::filesystem::exists(dir + "/second.gpkg"));
  // ud_check_request() neither consumes nor clears a cancel.
  ASSERT_EQ(ud_cancel(ctx), UD_OK);
  EXPECT_EQ(ud_check_request(ctx, bubenec_request("inspect").c_str()), UD_OK) << ud_errmsg(ctx);
  EXPECT_EQ(ud_run(ctx, bubenec_request("inspect").c_str(), nullptr, nullptr, nullptr), UD_INTERRUPTED);
  EXPECT_EQ(ud_run(ctx, bubenec_request("inspect").c_str(), nullptr, nullptr, nullptr), UD_OK) << ud_errmsg(ctx);
  ud_context_free(ctx);
  std::filesystem::remove_all(dir);
}

struct heard {
  std::vector<std::pair<int, std::string>> messages;
  std::vector<std::thread::id> threads;
};

void hear(int level, const char* message, void* data) {
  auto* log = static_cast<heard*>(data);
  log->messages.emplace_back(level, message);
  log->threads.push_back(std::this_thread::get_id());
}

bool heard_warning(const heard& log, const std::string& part) {
  return std::any_of(log.messages.begin(), log.messages.end(),
                     [&](const auto& m) { return m.first == UD_LOG_WARNING && m.second.find(part) != std::string::npos; });
}

TEST(CApi, LogCallbackHearsWarningsAsTheyHappenFailedRunsIncluded) {
  const std::string shapefile = urbandict::test::test_data("bad/plots_nodbf.shp");
  ud_context* ctx = nullptr;
  ASSERT_EQ(ud_context_new(&ctx), UD_OK);
  heard log;
  ASSERT_EQ(ud_set_log_callback(ctx, &hear, &log), UD_OK);
  const nlohmann::json inspect = {{"algorithm", "inspect"}, {"parameters", {{"parcels", shapefile}}}};
  char* report = nullptr;
  ASSERT_EQ(ud_run(ctx, inspect.dump().c_str(), nullptr, nullptr, &report), UD_OK) << ud_errmsg(ctx);
  const auto parsed = nlohmann::json::parse(report);
  ud_free(report);
  EXPECT_TRUE(heard_warning(log, "has no .dbf beside it")) << parsed["warnings"];
  // Each warning of the report was heard, as a warning.
  for (const auto& w : parsed["warnings"]) EXPECT_TRUE(heard_warning(log, w.get<std::string>())) << w;
  EXPECT_TRUE(std::any_of(log.messages.begin(), log.messages.end(), [](const auto& m) {
    return m.first == UD_LOG_NOTICE && m.second.find("parcels: read ") == 0;
  }));
  for (const auto& id : log.threads) EXPECT_EQ(id, std::this_thread::get_id());

  // A run that fails after reading the Shapefile (its buildings are missing) has said it too.
  heard failed;
  ASSERT_EQ(ud_set_log_callback(ctx, &hear, &failed), UD_OK);
  nlohmann::json failing = inspect;
  failing["parameters"]["buildings"] = "/nowhere/buildings.gpkg";
  EXPECT_EQ(ud_run(ctx, failing.dump().c_str(), nullptr, nullptr, &report), UD_INPUT_OPEN);
  EXPECT_TRUE(heard_warning(failed, "has no .dbf beside it"));

  // Removed, it hears nothing more.
  ASSERT_EQ(ud_set_log_callback(ctx, nullptr, nullptr), UD_OK);
  const std::size_t before = failed.messages.size();
  EXPECT_EQ(ud_run(ctx, inspect.dump().c_str(), nullptr, nullptr, nullptr), UD_OK);
  EXPECT_EQ(failed.messages.size(), before);
  ud_context_free(ctx);
}

// The threads of this process now: /proc/self/task has one entry per thread.
int threads_now() {
  int n = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator("/proc/self/task")) ++n;
  return n;
}

struct thread_watch {
  int most = 0;
};

int watch_threads(double, const char*, void* data) {
  auto* watch = static_cast<thread_watch*>(data);
  watch->most = std::max(watch->most, threads_now());
  return 1;
}

TEST(CApi, ThreadCapIsHonouredAndChangesNoByte) {
  const std::string dir = urbandict::test::scratch_dir("threadcap");
  ud_context* ctx = nullptr;
  ASSERT_EQ(ud_context_new(&ctx), UD_OK);
  EXPECT_EQ(ud_set_threads(ctx, -1), UD_MISUSE);
  EXPECT_NE(std::string(ud_errmsg(ctx)).find("not -1"), std::string::npos) << ud_errmsg(ctx);
  std::map<int, std::string> digests;
  std::map<int, std::string> reports;
  std::map<int, int> most;
  for (int threads : {1, 2}) {
    ASSERT_EQ(ud_set_threads(ctx, threads), UD_OK);
    const std::string output = dir + "/out.gpkg";
    std::filesystem::remove(output);
    thread_watch watch;
    const int before = threads_now();
    char* report = nullptr;
    ASSERT_EQ(ud_run(ctx, bubenec_request("build", output).c_str(), &watch_threads, &watch, &report), UD_OK) << ud_errmsg(ctx);
    reports[threads] = without_timings(report);
    ud_free(report);
    digests[threads] = urbandict::test::digest(output);
    most[threads] = watch.most - before;
  }
  // One thread: no worker was ever started. Two: the callback saw the one worker, so the
  // count would show a cap that is not honoured (a machine of one hardware thread has none).
  EXPECT_EQ(most[1], 0);
  EXPECT_EQ(most[2], std::thread::hardware_concurrency() >= 2 ? 1 : 0);
  EXPECT_EQ(digests[1], digests[2]);
  EXPECT_EQ(reports[1], reports[2]);
  ud_context_free(ctx);
  std::filesystem::remove_all(dir);
}

TEST(CApi, CheckRequestSaysWhatTheRunWouldWithoutRunning) {
  const std::string dir = urbandict::test::scratch_dir("check");
  ud_context* ctx = nullptr;
  ASSERT_EQ(ud_context_new(&ctx), UD_OK);
  EXPECT_EQ(ud_check_request(ctx, nullptr), UD_MISUSE);
  EXPECT_STREQ(ud_errmsg(ctx), "ud_check_request: request_json is NULL");

  const std::string output = dir + "/out.gpkg";
  EXPECT_EQ(ud_check_request(ctx, bubenec_request("build", output).c_str()), UD_OK) << ud_errmsg(ctx);
  EXPECT_STREQ(ud_errmsg(ctx), "");
  EXPECT_TRUE(std::filesystem::is_empty(dir));  // nothing written

  nlohmann::json request = nlohmann::json::parse(bubenec_request("build", output));
  auto expect = [&](const nlohmann::json& r, int status, const std::string& part) {
    EXPECT_EQ(ud_check_request(ctx, r.dump().c_str()), status) << r.dump();
    EXPECT_NE(std::string(ud_errmsg(ctx)).find(part), std::string::npos) << ud_errmsg(ctx);
    // The run itself fails the same way.
    EXPECT_EQ(ud_run(ctx, r.dump().c_str(), nullptr, nullptr, nullptr), status) << r.dump();
    EXPECT_NE(std::string(ud_errmsg(ctx)).find(part), std::string::npos) << ud_errmsg(ctx);
  };
  nlohmann::json r = request;
  r["parameters"]["eps"] = 0;
  expect(r, UD_BAD_REQUEST, "parameters.eps: must be greater than 0");
  r = request;
  r["parameters"]["buildings"] = dir + "/missing.gpkg";
  expect(r, UD_INPUT_OPEN, "buildings source '" + dir + "/missing.gpkg' does not exist");
  r = request;
  r["parameters"]["output"] = urbandict::test::sample_data("bubenec.gpkg");
  r["parameters"]["overwrite"] = true;
  expect(r, UD_OUTPUT, "is one of the inputs");
  r = request;
  r["parameters"]["output"] = dir + "/no/such/dir/out.gpkg";
  expect(r, UD_OUTPUT, "does not exist");
  const std::string fifo = dir + "/fifo.gpkg";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  r = request;
  r["parameters"]["parcels"] = fifo;
  expect(r, UD_INPUT_OPEN, "is a FIFO");
  std::filesystem::remove(fifo);
  EXPECT_TRUE(std::filesystem::is_empty(dir));
  ud_context_free(ctx);
  std::filesystem::remove_all(dir);
}

}  // namespace
