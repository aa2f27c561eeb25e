// The algorithm registry against schemas/v1/algorithms.json, the one declaration of the
// algorithms: every id of the schema has an entry and no entry is missing from it, each entry
// takes exactly the schema's parameters, and the typed parameters read what the request module
// validated and defaulted.
#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "request/request.hpp"
#include "request/schemas.hpp"
#include "run/algorithms/parameters.hpp"
#include "run/algorithms/registry.hpp"

namespace urbandict::run::algorithms {
namespace {

const nlohmann::json& schema() {
  static const nlohmann::json parsed = nlohmann::json::parse(request::embedded_schema("algorithms.json"));
  return parsed;
}

TEST(Registry, HasAnEntryForEveryAlgorithmOfTheSchemaAndNoOther) {
  std::vector<std::string> declared, registered;
  for (const auto& a : schema()["algorithms"]) declared.push_back(a["id"]);
  for (const entry& e : entries()) registered.emplace_back(e.id);
  EXPECT_EQ(registered, declared);  // one to one, in the schema's order
  EXPECT_EQ(std::set<std::string>(registered.begin(), registered.end()).size(), registered.size()) << "an id registered twice";
  for (const auto& id : declared) EXPECT_EQ(find(id).id, id);
  EXPECT_THROW(find("no_such_algorithm"), error);
}

TEST(Registry, EachEntryTakesTheSchemasParameters) {
  for (const auto& a : schema()["algorithms"]) {
    const entry& e = find(a["id"].get<std::string>());
    std::vector<std::string> declared = a["parameters"], taken(e.parameters.begin(), e.parameters.end());
    EXPECT_EQ(taken, declared) << e.id;
    for (const auto& name : taken) EXPECT_TRUE(schema()["parameters"].contains(name)) << e.id << " " << name;
  }
}

TEST(Registry, AnAlgorithmWritesResultsWhenTheSchemaListsItsLayers) {
  for (const auto& a : schema()["algorithms"]) {
    const entry& e = find(a["id"].get<std::string>());
    EXPECT_EQ(e.writes_result, !a["outputs"].empty()) << e.id;
    EXPECT_EQ(e.writes_result, e.results != nullptr) << e.id;
    EXPECT_NE(e.run, nullptr) << e.id;
    if (e.needs_cut_plan || e.needs_style) {
      EXPECT_TRUE(e.writes_result && e.reads_layers) << e.id;
    }
  }
}

TEST(TypedParameters, ReadTheValidatedRequestWithItsDefaults) {
  const auto build = request::parse(R"({"algorithm":"build","parameters":{"parcels":"a.gpkg","eps":[0.5,2],"output":"o.gpkg","error_norm":"max"}})");
  const auto p = build.parameters.get<build_params>();
  EXPECT_EQ(p.eps, (std::vector<double>{0.5, 2}));
  EXPECT_TRUE(p.eps_listed);
  EXPECT_EQ(p.parcels, "a.gpkg");
  EXPECT_FALSE(p.buildings);
  EXPECT_EQ(p.angles, schema()["parameters"]["angles"]["default"].get<int>());
  EXPECT_EQ(p.error_norm, choice::error_norm::max);
  EXPECT_EQ(name(p.local_search), schema()["parameters"]["local_search"]["default"].get<std::string>());
  EXPECT_EQ(p.output, "o.gpkg");

  const auto one = request::parse(R"({"algorithm":"build","parameters":{"buildings":"b.gpkg","eps":1,"output":"o.gpkg"}})");
  const auto q = one.parameters.get<build_params>();
  EXPECT_EQ(q.eps, (std::vector<double>{1}));
  EXPECT_FALSE(q.eps_listed);

  const auto cut = request::parse(R"({"algorithm":"cut","parameters":{"result":"r.gpkg","words":12,"output":"o.gpkg"}})");
  const auto c = cut.parameters.get<cut_params>();
  EXPECT_FALSE(c.eps);
  EXPECT_EQ(c.words, 12);
  EXPECT_FALSE(c.overwrite);
}

}  // namespace
}  // namespace urbandict::run::algorithms
