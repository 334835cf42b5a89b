// One serializer for the core's numbers: [re, im] or a bare real, arrays of
// rows, and the JSON Pointer of whatever entry is wrong.
#include "formation/api/json_codec.hpp"

#include <gtest/gtest.h>

#include "formation/api/problem.hpp"
#include "support/matrix_near.hpp"

namespace {

using namespace formation;
using nlohmann::json;

TEST(JsonCodec, ComplexIsAPairOrABareReal) {
  EXPECT_EQ(json::parse("[1.5, -2]").get<core::complex>(), core::complex(1.5, -2.0));
  EXPECT_EQ(json::parse("3").get<core::complex>(), core::complex(3.0, 0.0));
  EXPECT_EQ(json(core::complex(1.0, 2.0)).dump(), "[1.0,2.0]");
  EXPECT_THROW((void)json::parse("\"1+2i\"").get<core::complex>(), api::decode_error);
  EXPECT_THROW((void)json::parse("[1, 2, 3]").get<core::complex>(), api::decode_error);
}

TEST(JsonCodec, MatricesAreArraysOfRowsAndRoundTrip) {
  core::cmatrix m(2, 3);
  m << core::complex(1, 2), 3, core::complex(0, -1), 4, 5, 6;
  const json j = m;
  EXPECT_EQ(j.dump(), "[[[1.0,2.0],[3.0,0.0],[0.0,-1.0]],[[4.0,0.0],[5.0,0.0],[6.0,0.0]]]");
  EXPECT_MATRIX_NEAR(j.get<core::cmatrix>(), m, 0.0);
}

api::api_error field_error(const json& body, const std::string& key) {
  try {
    (void)api::field<core::cmatrix>(body, key);
  } catch (const api::api_error& e) {
    return e;
  }
  ADD_FAILURE() << "no error";
  return api::bad_request("none");
}

TEST(JsonCodec, ErrorsPointAtTheOffendingEntry) {
  EXPECT_EQ(field_error(json::parse(R"({"m": [[1, 2], [3, "x"]]})"), "m").fields().at(0).pointer,
            "/m/1/1");
  EXPECT_EQ(field_error(json::parse(R"({"m": [[1, 2], [3]]})"), "m").fields().at(0).pointer,
            "/m/1");
  const api::api_error missing = field_error(json::parse("{}"), "m");
  EXPECT_EQ(missing.status(), 422);
  EXPECT_EQ(missing.fields().at(0).pointer, "/m");
  // a type mismatch of a plain field names the field, without nlohmann's prefix
  try {
    (void)api::field<int>(json::parse(R"({"n": "six"})"), "n");
    ADD_FAILURE() << "no error";
  } catch (const api::api_error& e) {
    EXPECT_EQ(e.fields().at(0).pointer, "/n");
    EXPECT_EQ(std::string(e.what()).find("[json.exception"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(api::field<std::optional<int>>(json::parse("{}"), "n").has_value());
}

}  // namespace
