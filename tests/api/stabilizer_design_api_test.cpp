// The pairing, the design objectives and the quality report through
// POST /api/v1/stabilizers, …/verify and simulations. Spectra and costs are
// recomputed here from the returned d and σ with the tests' own solvers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "api/api_test_support.hpp"
#include "formation/api/sqlite_store.hpp"
#include "formation/core/transform.hpp"
#include "support/lyapunov_reference.hpp"
#include "support/test_support.hpp"

namespace {

using namespace formation;
using formation::test::api_client;
using formation::test::body_of;
using formation::test::gain_matrix;
using formation::test::kronecker_lq_cost;
using formation::test::reference_eigenvalues;
using nlohmann::json;

json transform_of(api_client& c, int n) {
  return body_of(c.post("/api/v1/transforms", {{"kind", "jacobi"}, {"n", n}}));
}

// K_z = Φ⁻¹DP from a response's d and pairing.
core::cmatrix gain_of(const json& s, const json& transform) {
  return gain_matrix(transform.at("inverse").get<core::cmatrix>(), s.at("d").get<core::cvector>(),
                     s.at("pairing").get<std::vector<int>>());
}

std::pair<int, json> post(api_client& c, const std::string& path, const json& body) {
  const api::response r = c.post(path, body);
  return {r.status, body_of(r)};
}

TEST(StabilizerDesignApi, EveryStabilizerCarriesItsPairingAndQualityReport) {
  api_client c;
  const json t = transform_of(c, 6);
  const auto [status, s] = post(c, "/api/v1/stabilizers", {{"transform_id", t.at("id")}});
  ASSERT_EQ(status, 201) << s;
  auto sigma = s.at("pairing").get<std::vector<int>>();
  std::sort(sigma.begin(), sigma.end());
  EXPECT_EQ(sigma, std::vector<int>({0, 1, 2, 3, 4, 5})) << s.at("pairing");
  EXPECT_EQ(s.at("objective"), "margin");
  const json& q = s.at("quality");
  const core::cmatrix k = gain_of(s, t);
  const double rate = reference_eigenvalues(k).real().minCoeff();
  EXPECT_NEAR(q.at("decay_rate").get<double>(), rate, 1e-9 * rate);
  EXPECT_NEAR(s.at("decay_rate").get<double>(), rate, 1e-9 * rate);
  EXPECT_LE(q.at("certified_decay_rate").get<double>(), rate);
  const double lq = kronecker_lq_cost(k, 1.0);
  EXPECT_NEAR(q.at("lq_cost").get<double>(), lq, 1e-7 * lq);
  EXPECT_NEAR(q.at("lq_ratio").get<double>(), lq / 6.0, 1e-7 * lq);  // optimum n√r
  EXPECT_GE(q.at("transient_peak").at("lower").get<double>(), 1.0);
  EXPECT_LE(q.at("transient_peak").at("upper").get<double>(),
            1.01 * q.at("transient_peak").at("lower").get<double>());
  for (const char* key : {"stability_radius", "delay_margin", "sampling_limit", "gain_norm",
                          "gain_spread", "eigenvalue_ratio"}) {
    const json& where = std::string(key) == "eigenvalue_ratio" ? s : q;
    EXPECT_TRUE(where.at(key).is_number()) << key;
  }
  // The stored document says the same.
  const json stored = body_of(c.get("/api/v1/stabilizers/" + s.at("id").get<std::string>()));
  EXPECT_EQ(stored.at("quality"), q);
  EXPECT_EQ(stored.at("pairing"), s.at("pairing"));
}

// Jacobi n = 12: the matched pairing's loop is stable (eig(Φ⁻¹DP) here) and
// swings far less than the given pairing's.
TEST(StabilizerDesignApi, TheMatchedPairingIsStableAndHasALowerTransientPeak) {
  api_client c;
  const json t = transform_of(c, 12);
  const auto [given_status, given] =
      post(c, "/api/v1/stabilizers", {{"transform_id", t.at("id")}, {"pairing", "given"}});
  const auto [status, matched] =
      post(c, "/api/v1/stabilizers", {{"transform_id", t.at("id")}, {"pairing", "matched"}});
  ASSERT_EQ(given_status, 201) << given;
  ASSERT_EQ(status, 201) << matched;
  const auto sigma = matched.at("pairing").get<std::vector<int>>();
  EXPECT_NE(sigma, given.at("pairing").get<std::vector<int>>());
  EXPECT_GT(reference_eigenvalues(gain_of(matched, t)).real().minCoeff(), 0.0);
  const double peak_given = given.at("quality").at("transient_peak").at("upper").get<double>();
  const double peak_matched = matched.at("quality").at("transient_peak").at("upper").get<double>();
  EXPECT_LT(2.0 * peak_matched, peak_given);
}

// The defaults (docs/stabilizers.md §5): the matched pairing, the margin
// objective, unpolished, for POST /stabilizers and for a simulation's own
// stabilizer alike.
TEST(StabilizerDesignApi, TheDefaultIsTheMatchedPairingUnpolished) {
  api_client c;
  const json t = transform_of(c, 12);
  const auto [status, by_default] =
      post(c, "/api/v1/stabilizers", {{"transform_id", t.at("id")}, {"rate", 1}});
  const auto [spelled_status, spelled] = post(c, "/api/v1/stabilizers",
                                              {{"transform_id", t.at("id")},
                                               {"rate", 1},
                                               {"pairing", "matched"},
                                               {"objective", "margin"},
                                               {"polish", false}});
  const auto [polished_status, polished] =
      post(c, "/api/v1/stabilizers", {{"transform_id", t.at("id")}, {"rate", 1}, {"polish", true}});
  ASSERT_EQ(status, 201) << by_default;
  ASSERT_EQ(spelled_status, 201) << spelled;
  ASSERT_EQ(polished_status, 201) << polished;
  EXPECT_EQ(by_default.at("d"), spelled.at("d"));
  EXPECT_EQ(by_default.at("pairing"), spelled.at("pairing"));
  EXPECT_NE(by_default.at("d"), polished.at("d"));
  const auto [run_status, run] =
      post(c, "/api/v1/simulations",
           {{"transform_id", t.at("id")},
            {"formation", {{"shape", {{"kind", "regular_polygon"}, {"n", 12}, {"side", 2}}}}},
            {"duration", 1}});
  ASSERT_EQ(run_status, 201) << run;
  EXPECT_EQ(run.at("request").at("pairing"), by_default.at("pairing")) << run.at("request");
  EXPECT_EQ(run.at("request").at("d"), by_default.at("d")) << run.at("request");
}

TEST(StabilizerDesignApi, ABadPairingIsRefusedWithItsPointer) {
  api_client c;
  const json t = transform_of(c, 4);
  for (const json& bad : {json({0, 1, 2}), json({0, 1, 1, 2}), json({0, 1, 2, 4294967296.0}),
                          json({0, 1, 2, 4294967296LL}), json("best"), json({0, 1, 2, -1})}) {
    const auto [status, p] =
        post(c, "/api/v1/stabilizers", {{"transform_id", t.at("id")}, {"pairing", bad}});
    EXPECT_EQ(status, 422) << bad;
    EXPECT_EQ(p.at("errors").at(0).at("pointer"), "/pairing") << bad << p;
  }
}

TEST(StabilizerDesignApi, TheLqObjectiveCostsLessThanTheMarginResult) {
  api_client c;
  const json t = transform_of(c, 8);
  const auto [s1, margin] = post(c, "/api/v1/stabilizers", {{"transform_id", t.at("id")}});
  const auto [s2, lq] =
      post(c, "/api/v1/stabilizers", {{"transform_id", t.at("id")}, {"objective", "lq"}});
  ASSERT_EQ(s2, 201) << lq;
  const double margin_cost = kronecker_lq_cost(gain_of(margin, t), 1.0);
  const double lq_cost = kronecker_lq_cost(gain_of(lq, t), 1.0);
  EXPECT_LT(lq_cost, margin_cost);
  EXPECT_NEAR(lq.at("quality").at("lq_cost").get<double>(), lq_cost, 1e-7 * lq_cost);
  EXPECT_EQ(lq.at("objective"), "lq");
  EXPECT_TRUE(lq.at("descent").at("iterations").is_number_integer());
  // With a rate the constraint holds.
  const auto [s3, rated] = post(c, "/api/v1/stabilizers",
                                {{"transform_id", t.at("id")}, {"objective", "lq"}, {"rate", 3}});
  ASSERT_EQ(s3, 201) << rated;
  EXPECT_GE(reference_eigenvalues(gain_of(rated, t)).real().minCoeff(), 3.0 * (1 - 1e-9));
}

// Jacobi n = 20, given pairing: the descent from the construction stops
// 1.36× below its best scaling; the chain start's descent is chosen and
// reaches 2× (docs/stabilizers.md, "lq").
TEST(StabilizerDesignApi, TheLqDescentReportsItsChainStart) {
  api_client c;
  const json t = transform_of(c, 20);
  const auto [status, lq] =
      post(c, "/api/v1/stabilizers",
           {{"transform_id", t.at("id")}, {"objective", "lq"}, {"pairing", "given"}});
  ASSERT_EQ(status, 201) << lq;
  const json& descent = lq.at("descent");
  const json& chain = descent.at("chain_start");
  ASSERT_TRUE(chain.is_object()) << descent;
  EXPECT_TRUE(chain.at("chosen").get<bool>()) << descent;
  EXPECT_TRUE(chain.at("iterations").is_number_integer());
  const double cost = kronecker_lq_cost(gain_of(lq, t), 1.0);
  EXPECT_NEAR(chain.at("value").get<double>(), cost, 1e-7 * cost);
  EXPECT_NEAR(descent.at("value").get<double>(), cost, 1e-7 * cost);
  EXPECT_LT(cost * 1.5, descent.at("best_scaled_start").get<double>()) << descent;
  const json small = transform_of(c, 6);
  const auto [s2, transient] =
      post(c, "/api/v1/stabilizers",
           {{"transform_id", small.at("id")}, {"objective", "transient"}, {"pairing", "given"}});
  ASSERT_EQ(s2, 201) << transient;
  EXPECT_TRUE(transient.at("descent").at("chain_start").is_null());
}

TEST(StabilizerDesignApi, TheAssignObjectivePlacesTheSpectrum) {
  api_client c;
  const json t = transform_of(c, 4);
  const auto [status, s] =
      post(c, "/api/v1/stabilizers",
           {{"transform_id", t.at("id")}, {"objective", "assign"}, {"spectrum", {1, 2, 3, 4}}});
  ASSERT_EQ(status, 201) << s;
  core::cvector lambda = reference_eigenvalues(gain_of(s, t));
  std::vector<double> re;
  for (const auto& z : lambda) {
    EXPECT_NEAR(z.imag(), 0.0, 1e-6);
    re.push_back(z.real());
  }
  std::sort(re.begin(), re.end());
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(re[static_cast<std::size_t>(k)], k + 1.0, 1e-6);
  EXPECT_LT(s.at("assignment").at("residual").get<double>(), 1e-6);
}

TEST(StabilizerDesignApi, ObjectiveOptionsThatDoNotGoTogetherAre422) {
  api_client c;
  const json t = {{"kind", "jacobi"}, {"n", 4}};
  const std::vector<std::pair<json, std::string>> cases = {
      {{{"transform", t}, {"objective", "assign"}, {"spectrum", {1, 2, 3, 4}}, {"rate", 1}},
       "/rate"},
      {{{"transform", t}, {"spectrum", {1, 2, 3, 4}}}, "/spectrum"},
      {{{"transform", t}, {"objective", "assign"}}, "/spectrum"},
      {{{"transform", t}, {"objective", "assign"}, {"spectrum", {1, 2, 3, -4}}}, "/spectrum"},
      {{{"transform", t}, {"objective", "assign"}, {"spectrum", {1, 2, 3}}}, "/spectrum"},
      {{{"transform", t}, {"objective", "lq"}, {"polish", true}}, "/polish"},
      {{{"transform", t}, {"objective", "best"}}, "/objective"},
      {{{"transform", t}, {"objective", "lq"}, {"dynamics", "double"}}, "/objective"},
      {{{"transform", t}, {"effort_weight", 0}}, "/effort_weight"},
  };
  for (const auto& [body, pointer] : cases) {
    const auto [status, p] = post(c, "/api/v1/stabilizers", body);
    EXPECT_EQ(status, 422) << body;
    EXPECT_EQ(p.at("errors").at(0).at("pointer"), pointer) << body << p;
  }
}

// verify: the report is opt-in; a pairing changes the loop checked.
TEST(StabilizerDesignApi, VerifyTakesAPairingAndReportsOnRequest) {
  api_client c;
  const json t = transform_of(c, 6);
  const auto [s0, matched] =
      post(c, "/api/v1/stabilizers", {{"transform_id", t.at("id")}, {"pairing", "matched"}});
  ASSERT_EQ(s0, 201) << matched;
  const json check = {
      {"transform_id", t.at("id")}, {"d", matched.at("d")}, {"pairing", matched.at("pairing")}};
  const auto [s1, plain] = post(c, "/api/v1/stabilizers/verify", check);
  ASSERT_EQ(s1, 200) << plain;
  EXPECT_TRUE(plain.at("stable").get<bool>());
  EXPECT_FALSE(plain.contains("quality"));
  json with_report = check;
  with_report["report"] = true;
  with_report["effort_weight"] = 0.5;
  const auto [s2, reported] = post(c, "/api/v1/stabilizers/verify", with_report);
  ASSERT_EQ(s2, 200) << reported;
  const double lq = kronecker_lq_cost(gain_of(matched, t), 0.5);
  EXPECT_NEAR(reported.at("quality").at("lq_cost").get<double>(), lq, 1e-7 * lq);
  EXPECT_EQ(reported.at("quality").at("effort_weight"), 0.5);
  json no_report = check;
  no_report["effort_weight"] = 0.5;
  EXPECT_EQ(post(c, "/api/v1/stabilizers/verify", no_report).first, 422);
  json matched_word = check;
  matched_word["pairing"] = "matched";
  EXPECT_EQ(post(c, "/api/v1/stabilizers/verify", matched_word).first, 422);
}

// A simulation runs the stored stabilizer's pairing, and its own stabilizer
// takes a pairing: both converge (a D made for PΦ⁻¹ run without P need not).
TEST(StabilizerDesignApi, SimulationsRunThePairing) {
  api_client c;
  const json t = transform_of(c, 6);
  const json f = body_of(c.post("/api/v1/formations",
                                {{"shape", {{"kind", "regular_polygon"}, {"n", 6}, {"side", 2}}}}));
  const auto [s0, matched] =
      post(c, "/api/v1/stabilizers",
           {{"transform_id", t.at("id")}, {"pairing", "matched"}, {"rate", 1}});
  ASSERT_EQ(s0, 201) << matched;
  const json common = {{"formation_id", f.at("id")},
                       {"initial", {{"random", {{"seed", 5}, {"radius", 5}}}}},
                       {"duration", 40},
                       {"sample_interval", 1}};
  json by_id = common;
  by_id["stabilizer_id"] = matched.at("id");
  json own = common;
  own["transform_id"] = t.at("id");
  own["pairing"] = "matched";
  for (const json& body : {by_id, own}) {
    const auto [status, run] = post(c, "/api/v1/simulations", body);
    ASSERT_EQ(status, 201) << run;
    EXPECT_EQ(run.at("status"), "completed") << run;
    EXPECT_LT(run.at("summary").at("final_error").get<double>(), 1e-6) << run;
    EXPECT_EQ(run.at("request").at("pairing"), matched.at("pairing")) << run;
  }
}

}  // namespace

namespace {

// A stabilizer stored in the earlier format (margin, a double integrator's
// min_real_part, no pairing or report) is brought to today's when a service
// starts over the store: renamed, paired with the identity, assessed, and
// still run by a simulation.
TEST(StabilizerDesignApi, StabilizersStoredInTheEarlierFormatAreUpgradedAtStartUp) {
  api::sqlite_store db(":memory:");
  std::string single_id, double_id;
  {
    api::service first(db);
    // The earlier format's stabilizers had the given pairing.
    const auto single =
        body_of(first.handle({"POST", "/api/v1/stabilizers", "application/json",
                              R"({"transform":{"kind":"jacobi","n":4},"pairing":"given"})"}));
    const auto second = body_of(first.handle(
        {"POST", "/api/v1/stabilizers", "application/json",
         R"({"transform":{"kind":"jacobi","n":4},"dynamics":"double","pairing":"given"})"}));
    for (json doc : {single, second}) {  // rewritten as the earlier format stored them
      const std::string id = doc.at("id");
      const bool second_order = doc.at("dynamics") == "double";
      doc.erase("id");
      for (const char* key : {"quality", "pairing", "objective", "decay_rate"}) {
        if (!second_order || std::string(key) != "decay_rate") doc.erase(key);
      }
      if (second_order) {
        doc["min_real_part"] = doc.at("sigma_min_real_part");
        doc["margin"] = doc.at("sigma_eigenvalue_ratio");
        doc.erase("sigma_min_real_part");
        doc.erase("sigma_eigenvalue_ratio");
      } else {
        doc["margin"] = doc.at("eigenvalue_ratio");
        doc.erase("eigenvalue_ratio");
      }
      (second_order ? double_id : single_id) = db.create("stabilizers", doc);
      db.remove("stabilizers", id);
    }
  }
  api::service restarted(db);
  const json single =
      body_of(restarted.handle({"GET", "/api/v1/stabilizers/" + single_id, "", ""}));
  EXPECT_FALSE(single.contains("margin"));
  EXPECT_TRUE(single.at("eigenvalue_ratio").is_number());
  EXPECT_EQ(single.at("pairing"), json({0, 1, 2, 3}));
  EXPECT_EQ(single.at("objective"), "margin");
  const core::cmatrix inverse = core::transform::jacobi(4).inverse();
  const double lq =
      kronecker_lq_cost(gain_matrix(inverse, single.at("d").get<core::cvector>(), {}), 1.0);
  EXPECT_NEAR(single.at("quality").at("lq_cost").get<double>(), lq, 1e-7 * lq);
  const json second =
      body_of(restarted.handle({"GET", "/api/v1/stabilizers/" + double_id, "", ""}));
  EXPECT_TRUE(second.at("sigma_min_real_part").is_number());
  EXPECT_FALSE(second.contains("min_real_part"));
  EXPECT_TRUE(second.at("quality").at("decay_rate").is_number());
  const auto run = body_of(restarted.handle(
      {"POST", "/api/v1/simulations", "application/json",
       json({{"stabilizer_id", double_id},
             {"dynamics", "double"},
             {"formation", {{"shape", {{"kind", "regular_polygon"}, {"n", 4}, {"side", 2}}}}},
             {"duration", 2}})
           .dump()}));
  EXPECT_EQ(run.at("status"), "completed") << run;
}

}  // namespace
