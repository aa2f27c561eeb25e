// The C ABI as a host uses it: contexts, errors, reports, progress and cancellation.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <string>
#include <thread>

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

}  // namespace
