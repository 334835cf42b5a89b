// One serializer for the core's numbers: [re, im] or a bare real, arrays of
// rows, and the JSON Pointer of whatever entry is wrong.
#include "formation/api/json_codec.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <limits>
#include <vector>

#include "api/api_test_support.hpp"
#include "formation/api/problem.hpp"
#include "support/matrix_near.hpp"

namespace {

using namespace formation;
using formation::test::nested_arrays;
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

// --- parse_object: the one parse of client JSON ---

api::api_error parse_error(const std::string& text, int max_depth) {
  try {
    (void)api::parse_object(text, max_depth);
  } catch (const api::api_error& e) {
    return e;
  }
  ADD_FAILURE() << "accepted: " << text.substr(0, 80);
  return api::bad_request("none");
}

TEST(ParseObject, DepthCountsEveryArrayAndObjectFromTheTopLevel) {
  // depth 3: the body, the array under "a", the object inside it
  const std::string three = R"({"a": [{"b": 1}], "c": 2})";
  EXPECT_EQ(api::parse_object(three, 3).at("c"), 2);
  const api::api_error e = parse_error(three, 2);
  EXPECT_EQ(e.status(), 400);
  EXPECT_EQ(e.slug(), "malformed-request");
  EXPECT_STREQ(e.what(), "the request body nests deeper than 2 levels");
  // exactly the limit passes, one more does not
  EXPECT_NO_THROW((void)api::parse_object("{\"x\":" + nested_arrays(63) + "}", 64));
  EXPECT_EQ(parse_error("{\"x\":" + nested_arrays(64) + "}", 64).status(), 400);
  // the text's name is the caller's
  try {
    (void)api::parse_object("[[[]]]", 2, "the message");
    ADD_FAILURE() << "accepted";
  } catch (const api::api_error& e2) {
    EXPECT_STREQ(e2.what(), "the message nests deeper than 2 levels");
  }
}

// 100,000 nested arrays in a field nobody reads, and a sum of sums 50,000
// deep: refused as soon as the limit is passed, in well under a second,
// without recursion over the depth (which would overflow the stack).
TEST(ParseObject, HostileNestingIsRefusedQuicklyAndWithoutRecursion) {
  const auto begin = std::chrono::steady_clock::now();
  const api::api_error arrays = parse_error("{\"colour\":" + nested_arrays(100'000) + "}", 64);
  EXPECT_EQ(arrays.status(), 400);
  std::string sum;
  for (int i = 0; i < 50'000; ++i) sum += R"({"kind":"sum","terms":[)";
  sum += "1";
  for (int i = 0; i < 50'000; ++i) sum += "]}";
  const api::api_error sums =
      parse_error(R"({"formation":{"points":[0,1],"scale":)" + sum + "}}", 64);
  EXPECT_EQ(sums.status(), 400);
  EXPECT_STREQ(sums.what(), "the request body nests deeper than 64 levels");
  EXPECT_LT(std::chrono::steady_clock::now() - begin, std::chrono::seconds(1));
}

TEST(ParseObject, MalformedTextAndNonObjectsAre400s) {
  EXPECT_STREQ(parse_error("{\"a\":", 64).what(), "the request body is not valid JSON");
  EXPECT_STREQ(parse_error("[1, 2]", 64).what(), "the request body must be a JSON object");
  EXPECT_STREQ(parse_error("{\"a\":\"\xff\"}", 64).what(), "the request body is not valid JSON");
}

// --- field<T>: nothing converted silently ---

template <class T>
std::string refusal(const std::string& value) {
  try {
    std::string text = R"({"v":)";  // appended: GCC 12 warns falsely on chained + here
    text += value;
    text += '}';
    (void)api::field<T>(json::parse(text), "v", "/at");
  } catch (const api::api_error& e) {
    EXPECT_EQ(e.fields().at(0).pointer, "/at/v");
    return e.what();
  }
  return "(accepted)";
}

TEST(StrictField, IntegersAreWholeNumbersWithinTheirType) {
  EXPECT_EQ(api::field<int>(json::parse(R"({"n": 6.0})"), "n"), 6);
  EXPECT_EQ(api::field<int>(json::parse(R"({"n": -2147483648})"), "n"), -2147483648);
  EXPECT_EQ(api::field<int>(json::parse(R"({"n": 2147483647})"), "n"), 2147483647);
  EXPECT_EQ(refusal<int>("2147483648"),
            "expected an integer in [-2147483648, 2147483647], got 2147483648");
  EXPECT_EQ(refusal<int>("-2147483649"),
            "expected an integer in [-2147483648, 2147483647], got -2147483649");
  EXPECT_EQ(refusal<int>("6.7"), "expected an integer, got 6.7");
  EXPECT_EQ(refusal<int>("true"), "expected an integer, got a boolean");
  EXPECT_EQ(refusal<int>("[6]"), "expected an integer, got an array");
  EXPECT_EQ(refusal<int>("2147483648.0"),
            "expected an integer in [-2147483648, 2147483647], got 2147483648.0");
  EXPECT_EQ(api::field<std::uint64_t>(json::parse(R"({"s": 18446744073709551615})"), "s"),
            18446744073709551615u);
  EXPECT_EQ(refusal<std::uint64_t>("-1"),
            "expected an integer in [0, 18446744073709551615], got -1");
  EXPECT_EQ(refusal<std::uint64_t>("1.8446744073709552e19"),
            "expected an integer in [0, 18446744073709551615], got 1.8446744073709552e+19");
  EXPECT_EQ(api::field<std::int64_t>(json::parse(R"({"s": -9223372036854775808})"), "s"),
            std::numeric_limits<std::int64_t>::min());
  EXPECT_EQ(refusal<std::int64_t>("9223372036854775808"),
            "expected an integer in [-9223372036854775808, 9223372036854775807], got "
            "9223372036854775808");
}

TEST(StrictField, NumbersBooleansStringsAndVectorsOfThem) {
  EXPECT_EQ(refusal<double>("true"), "expected a number, got a boolean");
  EXPECT_EQ(refusal<double>("\"1\""), "expected a number, got a string");
  EXPECT_EQ(api::field<double>(json::parse(R"({"x": 2})"), "x"), 2.0);
  EXPECT_EQ(refusal<bool>("1"), "expected true or false, got 1");
  EXPECT_EQ(refusal<bool>("\"true\""), "expected true or false, got a string");
  EXPECT_EQ(refusal<std::string>("5"), "expected a string, got 5");
  EXPECT_EQ(refusal<std::string>("{}"), "expected a string, got an object");
  try {
    (void)api::field<std::vector<int>>(json::parse(R"({"order": [0, 1, 2.5]})"), "order");
    ADD_FAILURE() << "accepted";
  } catch (const api::api_error& e) {
    EXPECT_EQ(e.fields().at(0).pointer, "/order/2");
  }
}

// --- allow_only ---

TEST(AllowOnly, EveryUnknownKeyIsNamedWithAnEscapedPointer) {
  EXPECT_NO_THROW(api::allow_only(json::parse(R"({"a": 1, "b": 2})"), {"a", "b", "c"}));
  try {
    api::allow_only(json::parse(R"({"a": 1, "x/y": 2, "~z": 3})"), {"a"}, "/shape");
    ADD_FAILURE() << "accepted";
  } catch (const api::api_error& e) {
    EXPECT_EQ(e.status(), 422);
    EXPECT_EQ(e.slug(), "unknown-field");
    ASSERT_EQ(e.fields().size(), 2u);
    EXPECT_EQ(e.fields()[0].pointer, "/shape/x~1y");
    EXPECT_EQ(e.fields()[1].pointer, "/shape/~0z");
    EXPECT_STREQ(e.what(), "unknown fields /shape/x~1y, /shape/~0z (known here: a)");
  }
  // a long list is summarised in the detail, every key still in errors[]
  json many = json::object();
  for (int i = 0; i < 8; ++i) {
    std::string key = "k";
    key += std::to_string(i);
    many[key] = i;
  }
  try {
    api::allow_only(many, {"kind"});
    ADD_FAILURE() << "accepted";
  } catch (const api::api_error& e) {
    EXPECT_EQ(e.fields().size(), 8u);
    EXPECT_NE(std::string(e.what()).find("and 3 more"), std::string::npos) << e.what();
  }
}

}  // namespace
