// The bad-input corpus (tests/e2e/bad_input_cases.json, files in tests/data/bad/ written by
// tests/data/make_bad_inputs.py): the command-line cases through the CLI and the request cases
// through the C ABI (a case may have both), each within a time bound. A case passes when the
// program ended by itself (no signal, no hang), with the expected exit status or C ABI status
// and message (or, for a run that completes, the expected accepted, repaired and rejected
// counts), leaving its output directory holding only a complete output or nothing, and every
// input file as it was.
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <regex>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>
#include <ogrsf_frmts.h>

#include "support/process.hpp"
#include "support/test_support.hpp"
#include "urbandict.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace std::chrono_literals;

// Far above what any case takes (a tenth of a second or so): reaching it is a hang.
constexpr auto case_bound = 30s;

const json& manifest() {
  static const json cases = [] {
    std::ifstream in(URBANDICT_BAD_CASES);
    return json::parse(in)["cases"];
  }();
  return cases;
}

// The manifest's placeholders, expanded for one case's output directory.
std::string expand(std::string text, const std::string& out_dir) {
  static const std::regex repeat(R"(\{repeat:(\d+):([^}]*)\})"), byte(R"(\{byte:(\d+)\})");
  std::smatch m;
  while (std::regex_search(text, m, repeat)) {
    std::string expanded;
    const auto n = std::stoul(m[1].str());
    const std::string unit = m[2].str();
    expanded.reserve(n * unit.size());
    for (std::size_t i = 0; i < n; ++i) expanded += unit;
    text = m.prefix().str() + expanded + m.suffix().str();
  }
  while (std::regex_search(text, m, byte)) text = m.prefix().str() + std::string(1, static_cast<char>(std::stoi(m[1].str()))) + m.suffix().str();
  const std::pair<std::string, std::string> places[] = {{"{bad}", std::string(URBANDICT_TEST_DATA) + "/bad"},
                                                        {"{data}", URBANDICT_TEST_DATA},
                                                        {"{sample}", URBANDICT_SAMPLE_DATA},
                                                        {"{out}", out_dir}};
  for (const auto& [key, value] : places)
    for (std::size_t at = text.find(key); at != std::string::npos; at = text.find(key, at + value.size())) text.replace(at, key.size(), value);
  return text;
}

json expand_json(const json& value, const std::string& out_dir) {
  if (value.is_string()) return expand(value.get<std::string>(), out_dir);
  json copy = value;
  if (value.is_object() || value.is_array())
    for (auto it = copy.begin(); it != copy.end(); ++it) *it = expand_json(*it, out_dir);
  if (value.is_object()) {  // keys may hold placeholders too
    json keyed = json::object();
    for (const auto& [key, member] : copy.items()) keyed[expand(key, out_dir)] = member;
    return keyed;
  }
  return copy;
}

// Every input a case names, with its sibling files (a Shapefile's .shx .dbf .prj...): path ->
// SHA-256. A directory counts with all its files.
std::map<std::string, std::string> input_digests(const std::vector<std::string>& texts) {
  std::map<std::string, std::string> digests;
  const std::string roots[] = {URBANDICT_TEST_DATA, URBANDICT_SAMPLE_DATA};
  for (const auto& text : texts) {
    if (std::none_of(std::begin(roots), std::end(roots), [&](const std::string& r) { return text.rfind(r, 0) == 0; })) continue;
    std::error_code ec;
    const fs::path path(text);
    if (fs::is_directory(path, ec)) {
      for (const auto& [p, d] : urbandict::test::digest_tree(path.string())) digests[p] = d;
      continue;
    }
    if (!fs::is_directory(path.parent_path(), ec)) continue;
    const std::string stem = path.stem().string();
    for (const auto& entry : fs::directory_iterator(path.parent_path()))
      if (entry.is_regular_file() && entry.path().stem().string() == stem) digests[entry.path().string()] = urbandict::test::digest(entry.path().string());
  }
  return digests;
}

// All files under the data directories (path -> size): a file made beside an input (.aux.xml,
// -wal, .gfs) shows here.
std::map<std::string, std::uintmax_t> data_listing() {
  std::map<std::string, std::uintmax_t> listing;
  for (const std::string root : {URBANDICT_TEST_DATA, URBANDICT_SAMPLE_DATA})
    for (const auto& entry : fs::recursive_directory_iterator(root))
      if (entry.is_regular_file()) listing[entry.path().string()] = entry.file_size();
  return listing;
}

std::vector<std::string> strings_of(const json& value) {
  std::vector<std::string> out;
  if (value.is_string()) out.push_back(value.get<std::string>());
  if (value.is_array() || value.is_object())
    for (const auto& member : value) {
      auto inner = strings_of(member);
      out.insert(out.end(), inner.begin(), inner.end());
    }
  return out;
}

std::string shortened(const std::string& s) { return s.size() > 2000 ? s.substr(0, 2000) + "... (" + std::to_string(s.size()) + " bytes)" : s; }

// The report checks of a run that completed.
void check_report(const json& c, const json& report) {
  const json& inputs = report["inputs"];
  const std::string role = c.value("input", inputs.contains("parcels") ? "parcels" : "buildings");
  ASSERT_TRUE(inputs.contains(role)) << report.dump(1);
  const json& input = inputs[role];
  if (c.contains("accepted")) { EXPECT_EQ(input["accepted"], c["accepted"]) << input.dump(1); }
  if (c.contains("repaired")) { EXPECT_EQ(input["repaired"], c["repaired"]) << input.dump(1); }
  if (c.contains("rejected")) {
    // The report's by_reason counts both sources; its examples (at most 20, all of them in
    // these small cases) name the source of each.
    ASSERT_LE(report["rejected"]["count"].get<int>(), 20) << "a corpus case must stay small enough to list every rejected feature";
    json by_reason = json::object();
    for (const auto& e : report["rejected"].value("examples", json::array()))
      if (e["source"] == role) by_reason[e["reason"].get<std::string>()] = by_reason.value(e["reason"].get<std::string>(), 0) + 1;
    std::int64_t expected_total = 0;
    for (const auto& [reason, n] : c["rejected"].items()) expected_total += n.get<std::int64_t>();
    EXPECT_EQ(input["rejected"].get<std::int64_t>(), expected_total) << input.dump(1);
    EXPECT_EQ(by_reason, c["rejected"]) << report["rejected"].dump(1);
    for (const auto& e : report["rejected"].value("examples", json::array())) {
      EXPECT_FALSE(e["detail"].get<std::string>().empty()) << "a rejected feature must say why: " << e.dump();
    }
  }
  if (c.contains("warning")) { EXPECT_NE(report.value("warnings", json::array()).dump().find(c["warning"].get<std::string>()), std::string::npos) << report["warnings"]; }
}

void check_output(const json& c, const std::string& out_dir, bool completed) {
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(out_dir)) left.push_back(e.path().string());
  if (!completed || !c.contains("output_features")) {
    EXPECT_TRUE(left.empty()) << "a failed run left " << left.size() << " file(s), the first " << (left.empty() ? "" : left.front());
    return;
  }
  ASSERT_EQ(left.size(), 1u) << "the output and nothing else (no temporary file) must be left";
  GDALAllRegister();
  GDALDataset* ds = GDALDataset::Open(left.front().c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY);
  ASSERT_NE(ds, nullptr) << left.front();
  for (const auto& [layer, n] : c["output_features"].items()) {
    OGRLayer* l = ds->GetLayerByName(layer.c_str());
    EXPECT_NE(l, nullptr) << layer;
    if (l != nullptr) { EXPECT_EQ(l->GetFeatureCount(), n.get<GIntBig>()) << layer; }
  }
  GDALClose(ds);
}

bool has_cli(const json& c) { return c.contains("cli"); }
bool has_request(const json& c) { return c.contains("request") || c.contains("request_text"); }

// The indices of the manifest's cases of one form: each suite is instantiated with its own
// cases only, so none of them skips.
std::vector<std::size_t> cases_with(bool (*form)(const json&)) {
  std::vector<std::size_t> indices;
  for (std::size_t i = 0; i < manifest().size(); ++i)
    if (form(manifest()[i])) indices.push_back(i);
  return indices;
}

// The cases given as a command line.
class BadInput : public ::testing::TestWithParam<std::size_t> {
protected:
  const json& the_case() const { return manifest()[GetParam()]; }
};

// The cases given as a request (JSON, or text that may not parse), run through ud_run().
class BadRequest : public ::testing::TestWithParam<std::size_t> {
protected:
  const json& the_case() const { return manifest()[GetParam()]; }
};

TEST_P(BadInput, ThroughTheCli) {
  const json& c = the_case();
  ASSERT_TRUE(has_cli(c)) << c["name"];
  const std::string out_dir = urbandict::test::scratch_dir("bad");
  std::vector<std::string> argv = {URBANDICT_CLI};
  for (const auto& a : c["cli"]) argv.push_back(expand(a.get<std::string>(), out_dir));
  argv.push_back("--quiet");
  const auto listing_before = data_listing();
  const auto digests_before = input_digests(argv);

  const auto r = urbandict::test::run_bounded(argv, case_bound);

  ASSERT_FALSE(r.timed_out) << "hang: still running after " << case_bound.count() << " s";
  ASSERT_TRUE(r.exited) << "crash: ended by signal " << r.signal << " (" << strsignal(r.signal) << ")\n" << shortened(r.err);
  const int expected_exit = c["exit"];
  EXPECT_EQ(r.exit_code, expected_exit) << shortened(r.err) << shortened(r.out);
  if (expected_exit != 0) {
    const std::string says = c.value("cli_says", c.value("says", ""));
    EXPECT_NE(r.err.find(expand(says, out_dir)), std::string::npos) << "expected the message to say: " << says << "\nit said: " << shortened(r.err);
    // Bad input is the user's to fix: never worded as a bug of urbandict.
    EXPECT_EQ(r.err.find("internal error"), std::string::npos) << shortened(r.err);
  } else if (r.exit_code == 0 && std::find(argv.begin(), argv.end(), "--json") != argv.end()) {
    check_report(c, json::parse(r.out));
  }
  check_output(c, out_dir, r.exit_code == 0);
  EXPECT_EQ(input_digests(argv), digests_before) << "an input file changed";
  EXPECT_EQ(data_listing(), listing_before) << "files appeared or changed size in tests/data or sample_gpkg";
  fs::remove_all(out_dir);
}

TEST_P(BadRequest, ThroughTheCApi) {
  const json& c = the_case();
  ASSERT_TRUE(has_request(c)) << c["name"];
  const std::string out_dir = urbandict::test::scratch_dir("bad");
  const std::string request = c.contains("request") ? expand_json(c["request"], out_dir).dump() : expand(c["request_text"], out_dir);
  const auto inputs = c.contains("request") ? strings_of(expand_json(c["request"], out_dir)) : std::vector<std::string>{};
  const auto listing_before = data_listing();
  const auto digests_before = input_digests(inputs);

  ud_context* ctx = nullptr;
  ASSERT_EQ(ud_context_new(&ctx), UD_OK);
  char* report = reinterpret_cast<char*>(1);
  auto running = std::async(std::launch::async, [&] { return ud_run(ctx, request.c_str(), nullptr, nullptr, &report); });
  if (running.wait_for(case_bound) != std::future_status::ready) {
    ud_cancel(ctx);
    if (running.wait_for(10s) != std::future_status::ready) {
      ADD_FAILURE() << "hang: ud_run still running after " << case_bound.count() << " s and a cancel";
      std::_Exit(1);  // the run cannot be stopped: nothing else can be checked
    }
    FAIL() << "hang: ud_run needed a cancel to return after " << case_bound.count() << " s";
  }
  const int status = running.get();
  EXPECT_EQ(status, c["status"].get<int>()) << ud_errmsg(ctx);
  EXPECT_EQ(ud_errcode(ctx), status);
  const std::string message = ud_errmsg(ctx);
  if (status != UD_OK) {
    EXPECT_EQ(report, nullptr) << "no report on failure";
    EXPECT_NE(message.find(expand(c["says"], out_dir)), std::string::npos) << "expected: " << c["says"] << "\ngot: " << shortened(message);
    EXPECT_LT(message.size(), 4096u) << "the message must stay readable, not echo a 10 MB value";
    EXPECT_NE(status, UD_ERROR) << "bad input reported as a bug of urbandict: " << shortened(message);
  }
  ud_free(status == UD_OK ? report : nullptr);
  ud_context_free(ctx);
  check_output(c, out_dir, status == UD_OK);
  EXPECT_EQ(input_digests(inputs), digests_before) << "an input file changed";
  EXPECT_EQ(data_listing(), listing_before) << "files appeared or changed size in tests/data or sample_gpkg";
  fs::remove_all(out_dir);
}

std::string case_name(const ::testing::TestParamInfo<std::size_t>& info) {
  std::string name = manifest()[info.param]["name"];
  for (auto& ch : name)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return name;
}

INSTANTIATE_TEST_SUITE_P(Corpus, BadInput, ::testing::ValuesIn(cases_with(has_cli)), case_name);
INSTANTIATE_TEST_SUITE_P(Corpus, BadRequest, ::testing::ValuesIn(cases_with(has_request)), case_name);

// The corpus covers what issue 7 lists, and every case has a form (so runs in a suite) and says
// what it expects.
TEST(BadInputCorpus, IsCompleteAndWellFormed) {
  std::set<std::string> names;
  for (const auto& c : manifest()) {
    EXPECT_TRUE(names.insert(c["name"]).second) << "two cases named " << c["name"];
    EXPECT_TRUE(has_cli(c) || has_request(c)) << c["name"];
    if (has_cli(c)) { EXPECT_TRUE(c.contains("exit")) << c["name"]; }
    if (has_request(c)) { EXPECT_TRUE(c.contains("status") && c.contains("says")) << c["name"]; }
    if (c.contains("exit") && c["exit"] != 0) { EXPECT_TRUE(c.contains("says") || c.contains("cli_says")) << c["name"]; }
  }
  EXPECT_GE(manifest().size(), 30u);
  const std::string all = manifest().dump();
  for (const char* kind : {"self_intersecting", "empty", "null", "zero_area", "sliver", "huge_coordinate", "nan", "lines_as_parcels",
                           "points_as_parcels", "mixed_types", "curved", "geometry/z", "geometry/m", "duplicated", "crs/none",
                           "mars", "not_overlapping", "truncated_gpkg", "corrupt_gpkg", "without_shx", "without_dbf", "without_prj",
                           "raster/broken_header", "quotes", "non_ascii", "sql", "wrong_type", "unknown_field", "limits/", "deep_nesting",
                           "10MB"})
    EXPECT_NE(all.find(kind), std::string::npos) << "no case of kind " << kind;
}

}  // namespace
