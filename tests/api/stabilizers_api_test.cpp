// POST /api/v1/stabilizers, GET …/{id} and POST …/verify. Stability is
// re-derived here from the returned d and pairing with the tests' own
// eigen-solver.
#include <gtest/gtest.h>

#include <vector>

#include "api/api_test_support.hpp"
#include "formation/core/transform.hpp"
#include "support/lyapunov_reference.hpp"
#include "support/test_support.hpp"

namespace {

using namespace formation;
using formation::test::api_client;
using formation::test::body_of;
using formation::test::gain_matrix;
using formation::test::reference_eigenvalues;
using nlohmann::json;

// min Re λ of K_z = Φ⁻¹DP, from the response's d and pairing σ.
double min_real_part_of(const json& stabilizer, const json& transform) {
  const core::cvector d = stabilizer.at("d").get<core::cvector>();
  const core::cmatrix inverse = transform.at("inverse").get<core::cmatrix>();
  return reference_eigenvalues(
             gain_matrix(inverse, d, stabilizer.at("pairing").get<std::vector<int>>()))
      .real()
      .minCoeff();
}

TEST(StabilizersApi, ByTransformIdIsStableAndStored) {
  api_client c;
  const json t = body_of(c.post("/api/v1/transforms", {{"kind", "jacobi"}, {"n", 6}}));
  const api::response r =
      c.post("/api/v1/stabilizers", {{"transform_id", t.at("id")}, {"rate", 2.0}});
  ASSERT_EQ(r.status, 201) << r.body;
  const json s = body_of(r);
  EXPECT_TRUE(s.at("stable").get<bool>());
  EXPECT_NEAR(min_real_part_of(s, t), 2.0, 1e-8);
  EXPECT_NEAR(s.at("min_real_part").get<double>(), 2.0, 1e-8);
  EXPECT_EQ(s.at("transform_id"), t.at("id"));
  EXPECT_EQ(s.at("ordering").size(), 6u);
  EXPECT_EQ(s.at("closed_loop_eigenvalues").size(), 6u);
  EXPECT_TRUE(s.at("certificate").at("certified").get<bool>());
  EXPECT_EQ(body_of(c.get("/api/v1/stabilizers/" + s.at("id").get<std::string>())), s);
  EXPECT_EQ(c.get("/api/v1/stabilizers/st_nothing").status, 404);
}

TEST(StabilizersApi, InlineTransformDoubleIntegrator) {
  api_client c;
  const api::response r =
      c.post("/api/v1/stabilizers",
             {{"transform", {{"kind", "paper_hexagon"}}}, {"dynamics", "double"}, {"gamma", 5.0}});
  ASSERT_EQ(r.status, 201) << r.body;
  const json s = body_of(r);
  EXPECT_TRUE(s.at("stable").get<bool>());
  EXPECT_EQ(s.at("gamma"), 5.0);
  EXPECT_LT(s.at("gamma_min").get<double>(), 5.0);
  EXPECT_EQ(s.at("d2").size(), 6u);
  EXPECT_EQ(s.at("closed_loop_eigenvalues").size(), 12u);
  EXPECT_FALSE(s.contains("transform_id"));
}

TEST(StabilizersApi, ImpossibilityAndGammaTooSmallAre422WithTheReason) {
  api_client c;
  // Φ⁻¹ = [[0, 1], [1, 0]]: with coordinate k driven by agent k the trace
  // of DΦ⁻¹ is 0 for every D; the matched pairing (the default) swaps them.
  const json swap = {{"kind", "matrix"}, {"matrix", {{0, 1}, {1, 0}}}};
  const api::response none =
      c.post("/api/v1/stabilizers", {{"transform", swap}, {"pairing", "given"}});
  EXPECT_EQ(none.status, 422);
  EXPECT_EQ(body_of(none).at("type"), "urn:formation:problem:proved-impossible");
  EXPECT_NE(body_of(none).at("detail").get<std::string>().find("trace"), std::string::npos);
  const api::response matched = c.post("/api/v1/stabilizers", {{"transform", swap}});
  ASSERT_EQ(matched.status, 201) << matched.body;
  EXPECT_EQ(body_of(matched).at("pairing"), json({1, 0}));
  EXPECT_TRUE(body_of(matched).at("stable").get<bool>());
  const api::response small =
      c.post("/api/v1/stabilizers",
             {{"transform", {{"kind", "jacobi"}, {"n", 6}}},
              {"dynamics", "double"},
              {"gamma", 1e-4},
              {"rate", 1}});  // the rate fixes D1's scale, so γ cannot be met by scaling it
  EXPECT_EQ(small.status, 422) << small.body;
  EXPECT_EQ(body_of(small).at("type"), "urn:formation:problem:gamma-too-small");
  EXPECT_EQ(body_of(small).at("errors").at(0).at("pointer"), "/gamma");  // the caller's γ
  EXPECT_FALSE(body_of(none).contains("errors"));  // no field is at fault there
  // Without a rate D1 is scaled up until the caller's γ is twice γ_min.
  const api::response scaled = c.post(
      "/api/v1/stabilizers",
      {{"transform", {{"kind", "jacobi"}, {"n", 6}}}, {"dynamics", "double"}, {"gamma", 1e-2}});
  ASSERT_EQ(scaled.status, 201) << scaled.body;
  EXPECT_DOUBLE_EQ(body_of(scaled).at("gamma").get<double>(), 1e-2);
  EXPECT_LT(body_of(scaled).at("gamma_min").get<double>(), 1e-2);
  EXPECT_TRUE(body_of(scaled).at("stable").get<bool>());
}

TEST(StabilizersApi, BadRequestsNameTheField) {
  api_client c;
  auto pointer_of = [&](const json& body) {
    const api::response r = c.post("/api/v1/stabilizers", body);
    EXPECT_EQ(r.status, 422) << r.body;
    return body_of(r).at("errors").at(0).at("pointer").get<std::string>();
  };
  EXPECT_EQ(pointer_of(json::object()), "/transform");
  EXPECT_EQ(pointer_of({{"transform_id", "tr_missing"}}), "/transform_id");
  EXPECT_EQ(pointer_of({{"transform", {{"kind", "jacobi"}, {"n", 0}}}}), "/transform/n");
  EXPECT_EQ(pointer_of({{"transform", {{"kind", "jacobi"}, {"n", 3}}}, {"rate", -1}}), "/rate");
  EXPECT_EQ(pointer_of({{"transform", {{"kind", "jacobi"}, {"n", 3}}}, {"dynamics", "triple"}}),
            "/dynamics");
  EXPECT_EQ(pointer_of({{"transform", {{"kind", "jacobi"}, {"n", 3}}}, {"gamma", 2}}), "/gamma");
}

TEST(StabilizersApi, VerifyChecksTheCallersD) {
  api_client c;
  // The paper's printed D for its own transform is not stabilizing (docs/mathematics.md §7).
  const json printed = json::parse(
      R"([[-1.414,-1.414],[-2.4498,2.4498],[-4.6189,-2.3095],[-3.7244,1.8622],[0,-1.6117],0.034])");
  const api::response bad = c.post("/api/v1/stabilizers/verify",
                                   {{"transform", {{"kind", "paper_hexagon"}}}, {"d", printed}});
  ASSERT_EQ(bad.status, 200) << bad.body;
  EXPECT_FALSE(body_of(bad).at("stable").get<bool>());
  EXPECT_LT(body_of(bad).at("min_real_part").get<double>(), 0.0);

  const json t = body_of(c.post("/api/v1/transforms", {{"kind", "jacobi"}, {"n", 6}}));
  const json s = body_of(c.post("/api/v1/stabilizers", {{"transform_id", t.at("id")}}));
  const api::response good =
      c.post("/api/v1/stabilizers/verify",
             {{"transform_id", t.at("id")}, {"d", s.at("d")}, {"pairing", s.at("pairing")}});
  EXPECT_TRUE(body_of(good).at("stable").get<bool>());
  const api::response twice = c.post("/api/v1/stabilizers/verify", {{"transform_id", t.at("id")},
                                                                    {"d", s.at("d")},
                                                                    {"pairing", s.at("pairing")},
                                                                    {"dynamics", "double"},
                                                                    {"gamma", 50.0}});
  ASSERT_EQ(twice.status, 200) << twice.body;
  EXPECT_TRUE(body_of(twice).at("stable").get<bool>());
  EXPECT_EQ(body_of(twice).at("closed_loop_eigenvalues").size(), 12u);
  // Without γ the default is taken from σ = eig(D₁·PA), with the caller's
  // pairing: the matched D of this chain is unstable with the given one.
  const api::response paired = c.post("/api/v1/stabilizers/verify", {{"transform_id", t.at("id")},
                                                                     {"d", s.at("d")},
                                                                     {"pairing", s.at("pairing")},
                                                                     {"dynamics", "double"}});
  ASSERT_EQ(paired.status, 200) << paired.body;
  const json p = body_of(paired);
  EXPECT_TRUE(p.at("stable").get<bool>());
  const std::vector<int> sigma_of = s.at("pairing").get<std::vector<int>>();
  const Eigen::MatrixXcd inverse = formation::core::transform::jacobi(6).inverse();
  Eigen::MatrixXcd pa(6, 6);
  for (int k = 0; k < 6; ++k) pa.row(k) = inverse.row(sigma_of[static_cast<std::size_t>(k)]);
  const Eigen::VectorXcd d = s.at("d").get<formation::core::cvector>();
  const Eigen::VectorXcd sigma = reference_eigenvalues(d.asDiagonal() * pa);
  const double gamma_min = p.at("gamma_min").get<double>();
  EXPECT_NEAR(p.at("gamma").get<double>(),
              2.0 * std::max(gamma_min, 1.0 / std::sqrt(sigma.cwiseAbs().minCoeff())),
              1e-9 * p.at("gamma").get<double>());
  const api::response wrong_size =
      c.post("/api/v1/stabilizers/verify", {{"transform_id", t.at("id")}, {"d", {1, 2}}});
  EXPECT_EQ(wrong_size.status, 422);
  EXPECT_EQ(body_of(wrong_size).at("errors").at(0).at("pointer"), "/d");
}

}  // namespace
