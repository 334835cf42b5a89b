// POST/GET/DELETE /api/v1/transforms and the list, through the service
// without sockets. Expected matrices are computed here from the definition.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "api/api_test_support.hpp"
#include "support/matrix_near.hpp"

namespace {

using namespace formation;
using formation::test::api_client;
using formation::test::body_of;
using formation::test::header;
using nlohmann::json;

TEST(TransformsApi, CreateJacobiReturns201WithLocationAndTheAnalysis) {
  api_client c;
  const api::response r =
      c.post("/api/v1/transforms", {{"kind", "jacobi"}, {"n", 3}, {"name", "three"}});
  ASSERT_EQ(r.status, 201) << r.body;
  const json body = body_of(r);
  const std::string id = body.at("id");
  EXPECT_EQ(header(r, "Location"), "/api/v1/transforms/" + id);
  EXPECT_EQ(body.at("n"), 3);
  EXPECT_EQ(body.at("name"), "three");
  // ξ_1 = √(1/2)(z_2 − z_1), ξ_2 = √(2/3)(z_3 − (z_1 + z_2)/2), ξ_3 = mean
  core::cmatrix want(3, 3);
  const double a = std::sqrt(0.5);
  const double b = std::sqrt(2.0 / 3.0);
  want << -a, a, 0, -b / 2, -b / 2, b, 1.0 / 3, 1.0 / 3, 1.0 / 3;
  EXPECT_MATRIX_NEAR(body.at("matrix").get<core::cmatrix>(), want, 1e-12);
  const core::cmatrix inverse = body.at("inverse").get<core::cmatrix>();
  EXPECT_MATRIX_NEAR(core::cmatrix(inverse * want), core::cmatrix::Identity(3, 3), 1e-12);
  // det A_1 = a_11 of the inverse
  EXPECT_NEAR(std::abs(body.at("leading_minors").at(0).get<core::complex>() - inverse(0, 0)), 0.0,
              1e-12);
  EXPECT_EQ(body.at("eigenvalues").size(), 3u);
  EXPECT_GT(body.at("condition_number").get<double>(), 1.0);

  const api::response again = c.get("/api/v1/transforms/" + id);
  ASSERT_EQ(again.status, 200);
  EXPECT_EQ(body_of(again), body);
}

// The matched pairing of Φ⁻¹ = [[0, 1], [1, 0]] swaps the agents; the
// given pairing's diagonal is zero (its log product null).
TEST(TransformsApi, TheAnalysisReportsTheMatchedPairing) {
  api_client c;
  const json swap =
      body_of(c.post("/api/v1/transforms", {{"kind", "matrix"}, {"matrix", {{0, 1}, {1, 0}}}}));
  const json& p = swap.at("pairing");
  EXPECT_EQ(p.at("matched"), json({1, 0}));
  EXPECT_TRUE(p.at("log_diagonal_product").at("given").is_null()) << p;
  EXPECT_EQ(p.at("log_diagonal_product").at("matched"), 0.0);
  EXPECT_EQ(p.at("smallest_diagonal").at("given"), 0.0);
  EXPECT_EQ(p.at("smallest_diagonal").at("matched"), 1.0);
  // Jacobi n = 6: the stabilizer's default pairing starts from this one.
  const json t = body_of(c.post("/api/v1/transforms", {{"kind", "jacobi"}, {"n", 6}}));
  const json s = body_of(c.post("/api/v1/stabilizers", {{"transform_id", t.at("id")}}));
  const auto sigma = t.at("pairing").at("matched").get<std::vector<int>>();
  const core::cmatrix inverse = t.at("inverse").get<core::cmatrix>();
  double log_product = 0.0;
  for (std::size_t k = 0; k < sigma.size(); ++k) {
    log_product += std::log(std::abs(inverse(sigma[k], static_cast<Eigen::Index>(k))));
  }
  EXPECT_NEAR(t.at("pairing").at("log_diagonal_product").at("matched").get<double>(), log_product,
              1e-12);
  EXPECT_GT(log_product, t.at("pairing").at("log_diagonal_product").at("given").get<double>());
  EXPECT_EQ(s.at("pairing").size(), sigma.size());
}

TEST(TransformsApi, MatrixPaperAndWeightsKinds) {
  api_client c;
  const api::response m =
      c.post("/api/v1/transforms", json::parse(R"({"kind":"matrix","matrix":[[2,1],[1,[3,1]]]})"));
  ASSERT_EQ(m.status, 201) << m.body;
  EXPECT_EQ(body_of(m).at("matrix").at(1).at(1), json::parse("[3.0,1.0]"));
  const api::response p = c.post("/api/v1/transforms", {{"kind", "paper_hexagon"}});
  ASSERT_EQ(p.status, 201);
  EXPECT_EQ(body_of(p).at("n"), 6);
  EXPECT_TRUE(body_of(p).at("leading_minors_vanish").get<bool>());
  const api::response w =
      c.post("/api/v1/transforms", json::parse(R"({"kind":"jacobi","n":2,"weights":[[0,1],2]})"));
  ASSERT_EQ(w.status, 201) << w.body;
  // W Φ: row 0 times i
  EXPECT_NEAR(body_of(w).at("matrix").at(0).at(0).at(1).get<double>(), -std::sqrt(0.5), 1e-12);
}

TEST(TransformsApi, BadInputNamesTheField) {
  api_client c;
  auto pointer_of = [&](const json& body) {
    const api::response r = c.post("/api/v1/transforms", body);
    EXPECT_EQ(r.status, 422) << r.body;
    return body_of(r).at("errors").at(0).at("pointer").get<std::string>();
  };
  EXPECT_EQ(pointer_of(json::parse(R"({"kind":"jacobi","n":3,"masses":[1,2,-3]})")), "/masses/2");
  EXPECT_EQ(pointer_of(json::parse(R"({"kind":"jacobi","n":1})")), "/n");
  EXPECT_EQ(pointer_of(json::parse(R"({"kind":"jacobi","n":1001})")), "/n");
  EXPECT_EQ(pointer_of(json::parse(R"({"kind":"jacobi","n":3,"order":[0,0,1]})")), "/order/1");
  EXPECT_EQ(pointer_of(json::parse(R"({"kind":"matrix","matrix":[[1,2],[2,4]]})")), "/matrix");
  EXPECT_EQ(pointer_of(json::parse(R"({"kind":"matrix","matrix":[[1,2],[3]]})")), "/matrix/1");
  EXPECT_EQ(pointer_of(json::parse(R"({"kind":"spiral"})")), "/kind");
  EXPECT_EQ(pointer_of(json::parse(R"({"n":3})")), "/kind");
  EXPECT_EQ(pointer_of(json::parse(R"({"kind":"jacobi","n":2,"weights":[1,0]})")), "/weights/1");
  const api::response malformed = c.call("POST", "/api/v1/transforms", "{\"kind\":");
  EXPECT_EQ(malformed.status, 400);
  EXPECT_EQ(c.call("POST", "/api/v1/transforms", "[1]").status, 400);
}

TEST(TransformsApi, ListIsPaginatedAndDeleteRemoves) {
  api_client c;
  std::vector<std::string> ids;
  for (int n = 2; n < 7; ++n) {
    ids.push_back(body_of(c.post("/api/v1/transforms", {{"kind", "jacobi"}, {"n", n}})).at("id"));
  }
  const json first = body_of(c.get("/api/v1/transforms?limit=2"));
  ASSERT_EQ(first.at("items").size(), 2u);
  EXPECT_EQ(first.at("items").at(0).at("id"), ids[0]);
  EXPECT_EQ(first.at("items").at(1).at("n"), 3);
  const json second = body_of(c.get(first.at("next").get<std::string>()));
  EXPECT_EQ(second.at("items").at(0).at("id"), ids[2]);
  const json last = body_of(c.get("/api/v1/transforms?limit=2&after=" + ids[3]));
  EXPECT_EQ(last.at("items").size(), 1u);
  EXPECT_FALSE(last.contains("next"));
  EXPECT_EQ(c.get("/api/v1/transforms?limit=0").status, 400);
  EXPECT_EQ(c.get("/api/v1/transforms?limit=x").status, 400);

  EXPECT_EQ(c.call("DELETE", "/api/v1/transforms/" + ids[1]).status, 204);
  EXPECT_EQ(c.get("/api/v1/transforms/" + ids[1]).status, 404);
  EXPECT_EQ(c.call("DELETE", "/api/v1/transforms/" + ids[1]).status, 404);
  EXPECT_EQ(body_of(c.get("/api/v1/transforms")).at("items").size(), 4u);
}

TEST(TransformsApi, HealthzAnswersOk) {
  api_client c;
  const api::response r = c.get("/healthz");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(body_of(r), json({{"status", "ok"}}));
}

}  // namespace
