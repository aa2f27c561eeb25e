// Requests are validated against schemas/v1 before anything is opened, and the error names
// the bad field.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "core/error.hpp"
#include "request/request.hpp"

namespace urbandict {
namespace {

std::string error_of(const std::string& request_json) {
  try {
    request::parse(request_json);
  } catch (const error& e) {
    EXPECT_EQ(e.code(), status::bad_request) << e.what();
    return e.what();
  }
  return "";
}

TEST(Request, ValidBuildGetsDefaults) {
  const auto r = request::parse(R"({"algorithm":"build","parameters":{"parcels":"a.gpkg","eps":1.5,"output":"o.gpkg"}})");
  EXPECT_EQ(r.algorithm, "build");
  EXPECT_DOUBLE_EQ(r.parameters["eps"].get<double>(), 1.5);
  EXPECT_EQ(r.output, "o.gpkg");
  EXPECT_FALSE(r.overwrite);
  ASSERT_TRUE(r.inputs.parcels);
  EXPECT_EQ(r.inputs.parcels->path, "a.gpkg");
  EXPECT_DOUBLE_EQ(r.inputs.min_area_m2, 1.0);
  EXPECT_DOUBLE_EQ(r.parameters["storey_height_m"].get<double>(), 3.0);
}

TEST(Request, BuildTakesAListOfEpsAndNoOtherAlgorithmDoes) {
  const auto r = request::parse(R"({"algorithm":"build","parameters":{"parcels":"a.gpkg","eps":[0.5,1,2],"output":"o.gpkg"}})");
  EXPECT_EQ(r.parameters["eps"].size(), 3u);
  EXPECT_NE(error_of(R"({"algorithm":"build","parameters":{"parcels":"a","eps":[0.5,0],"output":"o.gpkg"}})").find("parameters.eps[1]: must be greater than 0"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"build","parameters":{"parcels":"a","eps":[1,2,1],"output":"o.gpkg"}})").find("parameters.eps: 1 is given twice"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"build","parameters":{"parcels":"a","eps":[],"output":"o.gpkg"}})").find("parameters.eps: a list of 1 to 8 values, not 0"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"build","parameters":{"parcels":"a","eps":[1,2,3,4,5,6,7,8,9],"output":"o.gpkg"}})").find("a list of 1 to 8 values, not 9"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"build","parameters":{"parcels":"a","eps":["1"],"output":"o.gpkg"}})").find("parameters.eps[0]: must be a number"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"cut","parameters":{"result":"r.gpkg","eps":[0.5,1],"output":"o.gpkg"}})").find("parameters.eps: must be a number, not array"), std::string::npos);
}

TEST(Request, NamesTheBadField) {
  EXPECT_NE(error_of(R"({"algorithm":"build","parameters":{"parcels":"a","eps":-1,"output":"o.gpkg"}})").find("parameters.eps: must be greater than 0"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"build","parameters":{"parcels":"a","eps":"1","output":"o.gpkg"}})").find("parameters.eps: must be a number, not string"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"build","parameters":{"parcels":"a","output":"o.gpkg"}})").find("parameters.eps: is required"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"inspect","parameters":{"parcels":"a","colour":"red"}})").find("parameters.colour: is not a parameter of 'inspect'"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"inspect","parameters":{"parcels":"a","min_area_m2":-3}})").find("parameters.min_area_m2: must be at least 0"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"inspect","parameters":{"parcels":"a","building_share_min":2}})").find("parameters.building_share_min: must be at most 1"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"inspect","parameters":{"parcels":"a","overwrite":true}})").find("parameters.overwrite"), std::string::npos);
}

TEST(Request, EnvelopeAndCombinations) {
  EXPECT_NE(error_of(R"({"algorithm":"dance","parameters":{}})").find("request.algorithm: must be one of"), std::string::npos);
  EXPECT_NE(error_of(R"({"parameters":{}})").find("'algorithm' is required"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"inspect","parameters":{},"extra":1})").find("request.extra: is not a known field"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"inspect","parameters":{}})").find("at least one of parcels, buildings"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"inspect","parameters":{"buildings":"b","height_field":"h","floors_field":"f"}})").find("only one of height_field, floors_field"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"inspect","parameters":{"parcels":"a","height_field":"h"}})").find("parameters.height_field: needs parameters.buildings"), std::string::npos);
}

TEST(Request, SimilarityParameters) {
  EXPECT_NE(error_of(R"({"algorithm":"compare","parameters":{"parcels":"a","fid_a":1,"fid_b":2,"angles":63}})").find("parameters.angles: must be a multiple of 2"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"compare","parameters":{"parcels":"a","fid_a":1,"fid_b":2,"angles":100000}})").find("parameters.angles: must be at most 1024"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"compare","parameters":{"parcels":"a","fid_a":1,"fid_b":2,"error_norm":"mean"}})").find("parameters.error_norm: must be one of"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"compare","parameters":{"parcels":"a","fid_a":1.5,"fid_b":2}})").find("parameters.fid_a: must be an integer"), std::string::npos);
  EXPECT_NE(error_of(R"({"algorithm":"neighbours","parameters":{"parcels":"a"}})").find("parameters.fid: is required"), std::string::npos);
  const auto r = request::parse(R"({"algorithm":"neighbours","parameters":{"parcels":"a","fid":7}})");
  EXPECT_EQ(r.parameters["k"], 32);
  EXPECT_EQ(r.parameters["angles"], 64);
  EXPECT_EQ(r.parameters["error_units"], "metres");
  EXPECT_EQ(r.parameters["mirror"], false);
}

TEST(Request, RefusesMalformedAndHugeInput) {
  EXPECT_NE(error_of("{not json").find("not valid JSON"), std::string::npos);
  EXPECT_NE(error_of(std::string(10000, '[') + std::string(10000, ']')).find("nests deeper than 64"), std::string::npos);
  const std::string huge(10 * 1024 * 1024, 'x');
  EXPECT_NE(error_of(R"({"algorithm":"inspect","parameters":{"parcels":")" + huge + R"("}})").find("parameters.parcels: is 10485760 characters long"), std::string::npos);
}

TEST(Request, AlgorithmsDescriptionIsExpandedFromTheSchema) {
  const auto d = request::algorithms_description();
  std::set<std::string> ids;
  for (const auto& a : d["algorithms"]) ids.insert(a["id"]);
  for (const char* id : {"inspect", "build", "cut", "compare", "neighbours", "export"}) EXPECT_TRUE(ids.count(id)) << id;
  EXPECT_EQ(ids.size(), d["algorithms"].size()) << "algorithm ids are unique";
  bool saw_eps = false;
  for (const auto& a : d["algorithms"])
    for (const auto& p : a["parameters"]) {
      EXPECT_TRUE(p.contains("id") && p.contains("type") && p.contains("description") && p.contains("cli")) << p.dump();
      if (a["id"] == "build" && p["id"] == "eps") {
        saw_eps = true;
        EXPECT_TRUE(p["required"].get<bool>());
        EXPECT_EQ(p["exclusiveMinimum"], 0);
      }
    }
  EXPECT_TRUE(saw_eps);
}

}  // namespace
}  // namespace urbandict
