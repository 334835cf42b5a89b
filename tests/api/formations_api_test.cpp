// POST/GET /api/v1/formations: points or shapes, time functions, errors.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "api/api_test_support.hpp"
#include "formation/api/formation_json.hpp"
#include "formation/api/problem.hpp"
#include "support/matrix_near.hpp"

namespace {

using namespace formation;
using formation::test::api_client;
using formation::test::body_of;
using nlohmann::json;

TEST(FormationsApi, RegularPolygonWithTimeFunctions) {
  api_client c;
  const json spec = json::parse(R"({
    "shape": {"kind": "regular_polygon", "n": 4, "side": 2},
    "scale": {"kind": "sum", "terms": [1, {"kind": "sine", "amplitude": 0.5, "omega": 2}]},
    "rotation": {"kind": "linear", "rate": 0.1},
    "centroid": {"x": {"kind": "linear", "offset": 3, "rate": 1}, "y": -1}
  })");
  const api::response r = c.post("/api/v1/formations", spec);
  ASSERT_EQ(r.status, 201) << r.body;
  const json body = body_of(r);
  EXPECT_EQ(body.at("n"), 4);
  // at t = 0: scale 1, no rotation, centroid 3 − i; a square of side 2
  const core::cvector at0 = body.at("positions_at_0").get<core::cvector>();
  EXPECT_NEAR(std::abs(at0.mean() - core::complex(3, -1)), 0.0, 1e-12);
  for (Eigen::Index i = 0; i < 4; ++i) {
    EXPECT_NEAR(std::abs(at0(i) - at0((i + 1) % 4)), 2.0, 1e-12);
  }
  EXPECT_EQ(body_of(c.get("/api/v1/formations/" + body.at("id").get<std::string>())), body);
}

TEST(FormationsApi, TimeFunctionsEvaluateAsWritten) {
  const core::time_function f = api::time_function_from_json(
      json::parse(
          R"({"kind":"sum","terms":[2,{"kind":"sine","offset":1,"amplitude":3,"omega":2,"phase":0.5},{"kind":"linear","offset":0,"rate":-1}]})"),
      "/scale");
  const double t = 0.7;
  const core::time_jet jet = f.evaluate(t);
  EXPECT_NEAR(jet.value, 2 + 1 + 3 * std::sin(2 * t + 0.5) - t, 1e-12);
  EXPECT_NEAR(jet.first, 6 * std::cos(2 * t + 0.5) - 1, 1e-12);
  EXPECT_NEAR(jet.second, -12 * std::sin(2 * t + 0.5), 1e-12);
}

TEST(FormationsApi, PointsAndThePapersHexagon) {
  api_client c;
  const api::response p =
      c.post("/api/v1/formations", json::parse(R"({"points":[[0,0],[1,0],[0,1]]})"));
  ASSERT_EQ(p.status, 201) << p.body;
  EXPECT_EQ(body_of(p).at("n"), 3);
  const api::response h =
      c.post("/api/v1/formations", json::parse(R"({"shape":{"kind":"paper_hexagon","side":2}})"));
  ASSERT_EQ(h.status, 201) << h.body;
  // c(0) = 0 + i sin 0 = 0, side 2
  const core::cvector at0 = body_of(h).at("positions_at_0").get<core::cvector>();
  EXPECT_NEAR(std::abs(at0.mean()), 0.0, 1e-12);
  EXPECT_NEAR(std::abs(at0(0) - at0(1)), 2.0, 1e-12);
}

TEST(FormationsApi, BadSpecsNameTheField) {
  api_client c;
  auto pointer_of = [&](const std::string& body) {
    const api::response r = c.call("POST", "/api/v1/formations", body);
    EXPECT_EQ(r.status, 422) << r.body;
    return body_of(r).at("errors").at(0).at("pointer").get<std::string>();
  };
  EXPECT_EQ(pointer_of(R"({"points":[[0,0]]})"), "/points");
  EXPECT_EQ(pointer_of(R"({"points":[[0,0],"x"]})"), "/points/1");
  EXPECT_EQ(pointer_of(R"({})"), "/points");
  EXPECT_EQ(pointer_of(R"({"shape":{"kind":"regular_polygon","n":1}})"), "/shape/n");
  EXPECT_EQ(pointer_of(R"({"shape":{"kind":"regular_polygon","n":5,"side":-1}})"), "/shape/side");
  EXPECT_EQ(pointer_of(R"({"shape":{"kind":"star"}})"), "/shape/kind");
  EXPECT_EQ(pointer_of(R"({"points":[[0,0],[1,1]],"scale":{"kind":"cubic"}})"), "/scale/kind");
  EXPECT_EQ(pointer_of(R"({"points":[[0,0],[1,1]],"scale":{"kind":"sum","terms":[1,"x"]}})"),
            "/scale/terms/1");
  EXPECT_EQ(
      pointer_of(R"({"points":[[0,0],[1,1]],"centroid":{"x":{"kind":"linear","rate":"fast"}}})"),
      "/centroid/x/rate");
}

}  // namespace
