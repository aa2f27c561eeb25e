// The C ABI as a host uses it: contexts, errors, reports, progress and cancellation.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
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

}  // namespace
