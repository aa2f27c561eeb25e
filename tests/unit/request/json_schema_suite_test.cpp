// The request checker (request/json_check) against the JSON Schema Test Suite, draft 7, as
// Debian packages it (json-schema-test-suite): every case whose schema uses only keywords the
// checker implements must give the suite's answer for every one of its values, and every
// keyword the checker claims must be proven by cases of its own file. A case using another
// keyword is counted, not run: such a schema is refused when urbandict loads it.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "request/json_check.hpp"

namespace urbandict::request {
namespace {

namespace fs = std::filesystem;

TEST(JsonSchemaSuite, EveryClaimedKeywordGivesTheSuitesAnswers) {
  const fs::path suite = URBANDICT_JSON_SCHEMA_SUITE;
  ASSERT_TRUE(fs::is_directory(suite)) << suite << " is missing: install Debian's json-schema-test-suite (scripts/setup.sh does)";
  const std::set<std::string> claimed = {"type", "enum", "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "multipleOf",
                                         "minLength", "maxLength", "properties", "required", "additionalProperties"};
  std::map<std::string, int> values_run;  // per file
  int cases_run = 0, cases_refused = 0, values = 0;
  for (const auto& entry : fs::directory_iterator(suite)) {
    if (entry.path().extension() != ".json") continue;
    const std::string keyword = entry.path().stem().string();
    std::ifstream in(entry.path());
    const nlohmann::json cases = nlohmann::json::parse(in);
    for (const auto& c : cases) {
      try {
        check_supported(c["schema"], keyword);
      } catch (const error&) {
        ++cases_refused;
        continue;
      }
      ++cases_run;
      for (const auto& t : c["tests"]) {
        const bool valid = t["valid"].get<bool>();
        const auto violation = first_violation(t["data"], c["schema"], "value");
        EXPECT_EQ(!violation.has_value(), valid) << keyword << ": " << c["description"] << " / " << t["description"] << ": "
                                                 << (violation ? *violation : "no violation") << "\n  schema " << c["schema"].dump()
                                                 << "\n  data " << t["data"].dump();
        ++values_run[keyword];
        ++values;
      }
    }
  }
  for (const auto& keyword : claimed) EXPECT_GT(values_run[keyword], 0) << "no case proves " << keyword;
  RecordProperty("cases_run", cases_run);
  RecordProperty("cases_refused", cases_refused);
  RecordProperty("values", values);
  std::cout << cases_run << " cases (" << values << " values) run, " << cases_refused << " refused as unsupported\n";
}

// What the checker does not implement is refused when a schema is loaded, naming the keyword;
// our own schemas load.
TEST(JsonSchemaSuite, UnsupportedKeywordsAreRefusedAtLoad) {
  for (const char* schema : {R"({"type": "string", "pattern": "^a"})", R"({"properties": {"x": {"oneOf": []}}})",
                             R"({"additionalProperties": {"type": "string"}})", R"({"$ref": "#/definitions/x"})"}) {
    try {
      check_supported(nlohmann::json::parse(schema), "test");
      ADD_FAILURE() << schema << " was accepted";
    } catch (const error& e) {
      EXPECT_EQ(e.code(), status::internal) << schema;
      EXPECT_NE(std::string(e.what()).find("not"), std::string::npos) << e.what();
    }
  }
  EXPECT_NO_THROW(check_supported(nlohmann::json::parse(R"({"type": "number", "exclusiveMinimum": 0, "title": "eps", "cli": "--eps"})"), "test"));
}

}  // namespace
}  // namespace urbandict::request
