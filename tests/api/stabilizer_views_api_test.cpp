// GET /api/v1/stabilizers/{id}/gain, …/transient and …/transient.svg. The
// gains are rebuilt here from the stored d, σ and the transform's inverse,
// and the curve is checked against Eigen's matrix exponential.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <string>
#include <unsupported/Eigen/MatrixFunctions>
#include <vector>

#include "api/api_test_support.hpp"
#include "api/svg_check.hpp"
#include "formation/api/sqlite_store.hpp"
#include "support/lyapunov_reference.hpp"
#include "support/matrix_near.hpp"

namespace {

using namespace formation;
using formation::test::api_client;
using formation::test::body_of;
using formation::test::gain_matrix;
using formation::test::xml_problem;
using nlohmann::json;

struct stored {
  json transform;
  json stabilizer;
  std::string path;  // /api/v1/stabilizers/{id}
};

stored stabilizer(api_client& c, int n, json extra = json::object()) {
  stored out;
  out.transform = body_of(c.post("/api/v1/transforms", {{"kind", "jacobi"}, {"n", n}}));
  extra["transform_id"] = out.transform.at("id");
  const api::response r = c.post("/api/v1/stabilizers", extra);
  EXPECT_EQ(r.status, 201) << r.body;
  out.stabilizer = body_of(r);
  out.path = "/api/v1/stabilizers/" + out.stabilizer.at("id").get<std::string>();
  return out;
}

double two_norm(const Eigen::MatrixXcd& m) {
  return Eigen::JacobiSVD<Eigen::MatrixXcd>(m).singularValues()(0);
}

TEST(StabilizerViewsApi, GainsAreTheStoredLoopInBothDomains) {
  api_client c;
  const stored s = stabilizer(c, 6, {{"pairing", "matched"}});
  const api::response r = c.get(s.path + "/gain");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.content_type, "application/json");
  const json g = body_of(r);
  EXPECT_EQ(g.at("dynamics"), "single");
  EXPECT_EQ(g.at("pairing"), s.stabilizer.at("pairing"));
  const auto inverse = s.transform.at("inverse").get<core::cmatrix>();
  const auto d = s.stabilizer.at("d").get<core::cvector>();
  const auto sigma = s.stabilizer.at("pairing").get<std::vector<int>>();
  const Eigen::MatrixXcd k_z = gain_matrix(inverse, d, sigma);
  EXPECT_MATRIX_NEAR(g.at("gain_z").get<core::cmatrix>(), k_z, 1e-13);
  // K_ξ = Φ K_z Φ⁻¹: the same loop in the transformed coordinates.
  const auto phi = s.transform.at("matrix").get<core::cmatrix>();
  EXPECT_MATRIX_NEAR(g.at("gain_xi").get<core::cmatrix>(), Eigen::MatrixXcd(phi * k_z * inverse),
                     1e-10);
}

TEST(StabilizerViewsApi, DoubleIntegratorGainsUseD1AndD2) {
  api_client c;
  const stored s = stabilizer(c, 4, {{"dynamics", "double"}});
  const json g = body_of(c.get(s.path + "/gain"));
  EXPECT_EQ(g.at("dynamics"), "double");
  const auto inverse = s.transform.at("inverse").get<core::cmatrix>();
  const auto sigma = s.stabilizer.at("pairing").get<std::vector<int>>();
  EXPECT_MATRIX_NEAR(g.at("position_gain_z").get<core::cmatrix>(),
                     gain_matrix(inverse, s.stabilizer.at("d").get<core::cvector>(), sigma), 1e-13);
  EXPECT_MATRIX_NEAR(g.at("velocity_gain_z").get<core::cmatrix>(),
                     gain_matrix(inverse, s.stabilizer.at("d2").get<core::cvector>(), sigma),
                     1e-13);
  EXPECT_FALSE(g.contains("gain_z"));
}

TEST(StabilizerViewsApi, TransientCurveIsTheNormOfTheMatrixExponential) {
  api_client c;
  const stored s = stabilizer(c, 6);
  const api::response r = c.get(s.path + "/transient?horizon=4&points=9");
  ASSERT_EQ(r.status, 200) << r.body;
  const json curve = body_of(r);
  ASSERT_EQ(curve.at("norms").size(), 9u);
  const Eigen::MatrixXcd k = gain_matrix(s.transform.at("inverse").get<core::cmatrix>(),
                                         s.stabilizer.at("d").get<core::cvector>(),
                                         s.stabilizer.at("pairing").get<std::vector<int>>());
  double highest = 0.0;
  for (std::size_t i = 0; i < 9; ++i) {
    const double t = 0.5 * static_cast<double>(i);
    EXPECT_NEAR(curve["times"][i].get<double>(), t, 1e-12);
    const double expected = two_norm(Eigen::MatrixXcd(-k * t).exp());
    EXPECT_NEAR(curve["norms"][i].get<double>(), expected, 1e-5 * expected) << "t = " << t;
    highest = std::max(highest, expected);
  }
  EXPECT_NEAR(curve.at("grid_peak").at("value").get<double>(), highest, 1e-5 * highest);
  EXPECT_LE(highest, s.stabilizer.at("quality").at("transient_peak").at("upper").get<double>());
}

// The default grid reaches past the report's peak and down to where the
// a-priori bound has fallen to 1 %.
TEST(StabilizerViewsApi, DefaultGridCoversThePeakAndTheDecay) {
  api_client c;
  const stored s = stabilizer(c, 8);
  const json curve = body_of(c.get(s.path + "/transient"));
  EXPECT_EQ(curve.at("points"), 201);
  const json& peak = s.stabilizer.at("quality").at("transient_peak");
  EXPECT_GE(curve.at("horizon").get<double>(), 3.0 * peak.at("time").get<double>());
  EXPECT_LE(curve.at("norms").back().get<double>(), 0.01 * (1.0 + 1e-6));
  EXPECT_GE(curve.at("grid_peak").at("value").get<double>(), 0.9 * peak.at("lower").get<double>());
}

TEST(StabilizerViewsApi, GridParametersAreChecked) {
  api_client c;
  const stored s = stabilizer(c, 4);
  for (const char* query :
       {"horizon=0", "horizon=-1", "horizon=2e6", "horizon=1x", "horizon=", "horizon=nan",
        "points=1", "points=2.5", "points=300000", "points=abc"}) {
    const api::response r = c.get(s.path + "/transient?" + query);
    EXPECT_EQ(r.status, 400) << query << ": " << r.body;
    EXPECT_EQ(r.content_type, "application/problem+json") << query;
  }
  EXPECT_EQ(c.get("/api/v1/stabilizers/st_missing/transient").status, 404);
  EXPECT_EQ(c.get("/api/v1/stabilizers/st_missing/gain").status, 404);
}

TEST(StabilizerViewsApi, PointsAreBoundedByMaxSamples) {
  api::sqlite_store db(":memory:");
  api::limits bounds;
  bounds.max_samples = 50;
  api::service service(db, bounds);
  const auto call = [&](const std::string& method, const std::string& target, const json& body) {
    api::response r = service.handle({method, target, body.is_null() ? "" : "application/json",
                                      body.is_null() ? "" : body.dump()});
    r.body = api::whole_body(r);
    return r;
  };
  const json t = body_of(call("POST", "/api/v1/transforms", {{"kind", "jacobi"}, {"n", 4}}));
  const json st = body_of(call("POST", "/api/v1/stabilizers", {{"transform_id", t.at("id")}}));
  const std::string path = "/api/v1/stabilizers/" + st.at("id").get<std::string>();
  EXPECT_EQ(call("GET", path + "/transient?points=50", nullptr).status, 200);
  const api::response r = call("GET", path + "/transient?points=51", nullptr);
  EXPECT_EQ(r.status, 400) << r.body;
  EXPECT_NE(r.body.find("--max-samples"), std::string::npos) << r.body;
}

TEST(StabilizerViewsApi, TransientSvgDrawsEveryComparedCurve) {
  api_client c;
  const stored given = stabilizer(c, 6, {{"pairing", "given"}});
  const stored matched = stabilizer(c, 6, {{"pairing", "matched"}});
  const stored lq = stabilizer(c, 6, {{"pairing", "matched"}, {"objective", "lq"}});
  const std::string target =
      given.path + "/transient.svg?compare=" + matched.stabilizer.at("id").get<std::string>() +
      "," + lq.stabilizer.at("id").get<std::string>();
  const api::response r = c.get(target);
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.content_type, "image/svg+xml");
  EXPECT_EQ(xml_problem(r.body), "");
  for (const char* id : {"curve-0", "curve-1", "curve-2", "unit-line"}) {
    EXPECT_NE(r.body.find(std::string("id=\"") + id + "\""), std::string::npos) << id;
  }
  EXPECT_EQ(r.body.find("id=\"curve-3\""), std::string::npos);
  EXPECT_NE(r.body.find("lq, permuted pairing"), std::string::npos);
  EXPECT_NE(r.body.find("margin, given pairing"), std::string::npos);
}

TEST(StabilizerViewsApi, TransientSvgRefusesBadComparisons) {
  api_client c;
  const stored single = stabilizer(c, 4);
  const stored second = stabilizer(c, 4, {{"dynamics", "double"}});
  EXPECT_EQ(
      c.get(single.path + "/transient.svg?compare=" + second.stabilizer.at("id").get<std::string>())
          .status,
      400);
  EXPECT_EQ(c.get(single.path + "/transient.svg?compare=st_missing").status, 404);
  EXPECT_EQ(c.get(single.path + "/transient.svg?compare=,").status, 400);
  const std::string id = single.stabilizer.at("id").get<std::string>();
  std::string eight = id;
  for (int i = 1; i < 8; ++i) eight += "," + id;
  EXPECT_EQ(c.get(single.path + "/transient.svg?compare=" + eight).status, 400);
}

}  // namespace
