// Compute budgets: admission from the cost model (422 too-costly), the
// deadline of max_compute_seconds for synchronous handlers, 202 runs and
// live streams (422 deadline-exceeded, or a run stored as failed), a client
// that disconnects, the caps on a simulation's work and samples, and the
// runner's separate slots for POSTed and live runs.
#include "formation/api/compute_budget.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <future>
#include <memory>
#include <random>
#include <thread>

#include "api/api_test_support.hpp"
#include "formation/api/sqlite_store.hpp"
#include "formation/api/stream_service.hpp"

namespace {

using namespace formation;
using formation::test::body_of;
using formation::test::header;
using formation::test::hexagon_run;
using nlohmann::json;
using clock_type = std::chrono::steady_clock;

struct client {
  explicit client(api::limits l) : service(db, l) {}
  api::sqlite_store db{":memory:"};
  api::service service;

  api::response post(const std::string& target, const json& body,
                     std::shared_ptr<const std::atomic<bool>> abandoned = nullptr) {
    api::request r{"POST", target, "application/json", body.dump()};
    r.abandoned = std::move(abandoned);
    return service.handle(r);
  }
  api::response call(const std::string& method, const std::string& target) {
    return service.handle({method, target, "", ""});
  }
};

api::limits with(double max_seconds, double speed = 1.0) {
  api::limits l;
  l.max_compute_seconds = max_seconds;
  l.compute_speed = speed;
  return l;
}

double seconds_since(clock_type::time_point start) {
  return std::chrono::duration<double>(clock_type::now() - start).count();
}

std::string slug_of(const api::response& r) {
  return body_of(r).at("type").get<std::string>().substr(
      std::string("urn:formation:problem:").size());
}

// A Jacobi chain in reversed order (n−1, …, 1, 0) with the given pairing:
// neither the unit-step nor the level D handles its Φ⁻¹ (the level D finds
// no triangular level in it), so it takes the costly greedy search these
// tests need, seconds at n = 150. The paper's order takes the level D, a
// fraction of a second.
json reversed_chain(int n) {
  json order = json::array();
  for (int i = n - 1; i >= 0; --i) order.push_back(i);
  return {{"kind", "jacobi"}, {"n", n}, {"order", order}};
}
json jacobi(int n) { return {{"transform", reversed_chain(n)}, {"pairing", "given"}}; }
json paper_order(int n) {
  return {{"transform", {{"kind", "jacobi"}, {"n", n}}}, {"pairing", "given"}};
}

json wait_until_done(client& c, const std::string& location, double seconds) {
  const auto start = clock_type::now();
  json doc = body_of(c.call("GET", location));
  while (doc.at("status") == "running" && seconds_since(start) < seconds) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    doc = body_of(c.call("GET", location));
  }
  return doc;
}

std::string location_of(const api::response& r) {
  for (const auto& [key, value] : r.headers) {
    if (key == "Location") return value;
  }
  return "";
}

TEST(ComputeBudget, AStabilizerOverTheCostModelIsRefusedBeforeItRuns) {
  client c(with(0.2));
  const auto start = clock_type::now();
  const api::response r = c.post("/api/v1/stabilizers", jacobi(200));
  EXPECT_LT(seconds_since(start), 0.5);
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(slug_of(r), "too-costly");
  const std::string detail = body_of(r).at("detail");
  EXPECT_NE(detail.find("n = 200"), std::string::npos) << detail;
  EXPECT_NE(detail.find("--max-compute-seconds"), std::string::npos) << detail;
}

// The unit-step and the level D fail and the O(n⁴) greedy search is refused
// when the search comes to it, not after the deadline.
TEST(ComputeBudget, TheGreedySearchIsRefusedWhenTheUnitStepAndLevelDFail) {
  client c(with(2.0));
  const auto start = clock_type::now();
  const api::response r = c.post("/api/v1/stabilizers", jacobi(100));
  EXPECT_LT(seconds_since(start), 1.5);
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(slug_of(r), "too-costly");
  EXPECT_NE(body_of(r).at("detail").get<std::string>().find("greedy"), std::string::npos);
}

// The paper's chain order takes the level D after the unit-step D fails:
// admitted when it comes to it, and refused there when what is left of the
// limit does not cover it. The figures keep clear of how long a sanitizer
// build takes.
TEST(ComputeBudget, ThePapersChainOrderTakesTheLevelDAtItsOwnCost) {
  {
    // n = 100 on a machine declared 40 times slower: the level D with the
    // quality report (2 + 4 s by the model) fits in 12 s, the component
    // search after it (10 + 4 s) does not, nor the greedy search, so the
    // level D is the answer: its ordering is level by level, the even
    // indices first. The test takes about 0.1 s of a release build, and a
    // sanitizer build under load has needed over ten times that.
    client c(with(12.0, 1.0 / 40.0));
    const api::response r = c.post("/api/v1/stabilizers", paper_order(100));
    ASSERT_EQ(r.status, 201) << r.body;
    const json ordering = body_of(r).at("ordering");
    ASSERT_EQ(ordering.size(), 100U);
    for (int k = 0; k < 50; ++k) EXPECT_EQ(ordering[static_cast<std::size_t>(k)], 2 * k);
  }
  {
    // Declared 4 times slower with 40 s, the component search (1 + 0.4 s)
    // fits and its D replaces the level D: not level by level, and a ρ
    // above the 0.0517 of the greedy search that ran there before.
    client c(with(40.0, 0.25));
    const api::response r = c.post("/api/v1/stabilizers", paper_order(100));
    ASSERT_EQ(r.status, 201) << r.body;
    const json body = body_of(r);
    EXPECT_NE(body.at("ordering").at(0), 0) << body.at("ordering").dump();
    EXPECT_GT(body.at("eigenvalue_ratio").get<double>(), 0.0517);
  }
  // n = 300 on a machine declared 80 times slower: the first try with the
  // quality report after it (95 + 216 s) fits in 315 s, the level D with the
  // report (108 + 216 s) does not.
  client c(with(315.0, 1.0 / 80.0));
  const api::response r = c.post("/api/v1/stabilizers", paper_order(300));
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(slug_of(r), "too-costly");
  EXPECT_NE(body_of(r).at("detail").get<std::string>().find("level stabilizer at n = 300"),
            std::string::npos)
      << r.body;
}

// The design objective and the quality report are priced with the first
// try: on a machine declared 100 times slower, n = 20 with the margin
// objective (2.2 s by the model) and lq (6.2 s) fit in 10 s; lq with a rate
// (18 s), transient (22 s) and assign (242 s) do not, and are refused
// before anything runs. So is a simulation's own stabilizer with lq and a
// rate.
TEST(ComputeBudget, TheDesignObjectiveIsPricedBeforeItRuns) {
  client c(with(10.0, 0.01));
  const json margin = {{"transform", {{"kind", "jacobi"}, {"n", 20}}}};
  EXPECT_EQ(c.post("/api/v1/stabilizers", margin).status, 201);
  json lq = margin;
  lq["objective"] = "lq";
  EXPECT_EQ(c.post("/api/v1/stabilizers", lq).status, 201);
  json costly = lq;
  costly["rate"] = 1.0;
  json transient = margin;
  transient["objective"] = "transient";
  json assign = margin;
  assign["objective"] = "assign";
  json spectrum = json::array();
  for (int k = 1; k <= 20; ++k) spectrum.push_back(k);
  assign["spectrum"] = spectrum;
  for (const auto& [body, name] :
       {std::pair{costly, "lq"}, std::pair{transient, "transient"}, std::pair{assign, "assign"}}) {
    const auto start = clock_type::now();
    const api::response r = c.post("/api/v1/stabilizers", body);
    EXPECT_LT(seconds_since(start), 1.0) << name;
    ASSERT_EQ(r.status, 422) << name << ": " << r.body;
    EXPECT_EQ(slug_of(r), "too-costly") << name;
    EXPECT_NE(
        body_of(r).at("detail").get<std::string>().find(std::string("the ") + name + " objective"),
        std::string::npos)
        << r.body;
  }
  const json run = {
      {"transform", margin["transform"]},
      {"formation", {{"shape", {{"kind", "regular_polygon"}, {"n", 20}, {"side", 1.5}}}}},
      {"duration", 0.2},
      {"sample_interval", 0.1},
      {"objective", "lq"},
      {"rate", 1.0}};
  const api::response refused = c.post("/api/v1/simulations", run);
  ASSERT_EQ(refused.status, 422) << refused.body;
  EXPECT_EQ(slug_of(refused), "too-costly");
}

// The verification's quality report is priced when it is asked for: on a
// machine declared 10,000 times slower, n = 20 verifies in 2 s by the model
// and its report would add 8 s, over the 5 s allowed.
TEST(ComputeBudget, AVerificationsReportIsPricedWhenAskedFor) {
  client c(with(5.0, 1e-4));
  const json transform = {{"kind", "jacobi"}, {"n", 20}};
  json body = {{"transform", transform}, {"d", json::array()}};
  for (int k = 0; k < 20; ++k) body["d"].push_back(1.0);
  EXPECT_NE(c.post("/api/v1/stabilizers/verify", body).status, 422);
  body["report"] = true;
  const api::response r = c.post("/api/v1/stabilizers/verify", body);
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(slug_of(r), "too-costly");
  EXPECT_NE(body_of(r).at("detail").get<std::string>().find("quality report"), std::string::npos);
}

// A complex transform's search runs in complex arithmetic, priced at three
// times the real one (docs/security.md, "Compute budgets"). On a machine
// declared 100× slower, n = 10's worst case is 0.13 s real and 0.39 s
// complex: a budget of 0.25 s admits the real matrix and refuses the same
// matrix with imaginary parts, inline or stored; complex weights on the
// real matrix are priced as real.
TEST(ComputeBudget, ASimulationsComplexTransformIsPricedAsComplex) {
  client c(with(0.25, 0.01));
  const int n = 10;
  std::mt19937_64 rng(1234);
  std::uniform_real_distribution<double> entry(-1.0, 1.0);
  json real_rows = json::array();
  json complex_rows = json::array();
  for (int i = 0; i < n; ++i) {
    json real_row = json::array();
    json complex_row = json::array();
    for (int j = 0; j < n; ++j) {
      const double re = entry(rng) + (i == j ? 4.0 : 0.0);
      real_row.push_back(re);
      complex_row.push_back(json::array({re, entry(rng)}));
    }
    real_rows.push_back(real_row);
    complex_rows.push_back(complex_row);
  }
  json run = {{"transform", {{"kind", "matrix"}, {"matrix", real_rows}}},
              {"formation", {{"shape", {{"kind", "regular_polygon"}, {"n", n}, {"side", 1.5}}}}},
              {"duration", 0.2},
              {"sample_interval", 0.1}};
  const api::response admitted = c.post("/api/v1/simulations", run);
  EXPECT_EQ(admitted.status, 201) << admitted.body;

  auto expect_refused_as_complex = [&](const json& body) {
    const api::response refused = c.post("/api/v1/simulations", body);
    ASSERT_EQ(refused.status, 422) << refused.body;
    EXPECT_EQ(slug_of(refused), "too-costly");
    EXPECT_NE(body_of(refused).at("detail").get<std::string>().find("in complex arithmetic"),
              std::string::npos)
        << refused.body;
  };
  run["transform"]["matrix"] = complex_rows;
  expect_refused_as_complex(run);

  const api::response stored =
      c.post("/api/v1/transforms", {{"kind", "matrix"}, {"matrix", complex_rows}});
  ASSERT_EQ(stored.status, 201) << stored.body;
  json by_id = run;
  by_id.erase("transform");
  by_id["transform_id"] = body_of(stored).at("id");
  expect_refused_as_complex(by_id);
  const api::response stored_real =
      c.post("/api/v1/transforms", {{"kind", "matrix"}, {"matrix", real_rows}});
  ASSERT_EQ(stored_real.status, 201) << stored_real.body;
  by_id["transform_id"] = body_of(stored_real).at("id");
  EXPECT_EQ(c.post("/api/v1/simulations", by_id).status, 201);

  // Complex weights on the real matrix: the stabilizer is found on the
  // real base (core::stabilize_single), and priced so.
  json weights = json::array();
  for (int i = 0; i < n; ++i) weights.push_back(json::array({1.0, i == 3 ? 0.5 : 0.0}));
  json weighted = run;
  weighted["transform"] = {{"kind", "matrix"}, {"matrix", real_rows}, {"weights", weights}};
  const api::response admitted_weighted = c.post("/api/v1/simulations", weighted);
  EXPECT_EQ(admitted_weighted.status, 201) << admitted_weighted.body;
}

// POST /stabilizers prices a weighted transform's search on its base: on
// the machine of the test above, the reversed chain at n = 10 (the greedy
// search, 0.13 s real, 0.39 s complex) with complex weights is admitted;
// the same Φ given as a complex matrix has no real base and is refused.
TEST(ComputeBudget, AWeightedTransformsStabilizerIsPricedOnItsBase) {
  client c(with(0.25, 0.01));
  const int n = 10;
  json weighted = reversed_chain(n);
  json weights = json::array();
  for (int i = 0; i < n; ++i) weights.push_back(json::array({1.0 + 0.1 * i, 0.5}));
  weighted["weights"] = weights;
  const api::response found =
      c.post("/api/v1/stabilizers", {{"transform", weighted}, {"pairing", "given"}});
  EXPECT_EQ(found.status, 201) << found.body;

  const api::response stored = c.post("/api/v1/transforms", weighted);
  ASSERT_EQ(stored.status, 201) << stored.body;
  const json phi = {{"kind", "matrix"}, {"matrix", body_of(stored).at("matrix")}};
  const api::response refused =
      c.post("/api/v1/stabilizers", {{"transform", phi}, {"pairing", "given"}});
  ASSERT_EQ(refused.status, 422) << refused.body;
  EXPECT_EQ(slug_of(refused), "too-costly");
}

// Admission fooled (a machine declared a million times faster): the
// deadline stops the search.
TEST(ComputeBudget, TheDeadlineStopsASynchronousStabilizer) {
  client c(with(0.5, 1e6));
  const auto start = clock_type::now();
  const api::response r = c.post("/api/v1/stabilizers", jacobi(150));
  const double took = seconds_since(start);
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(slug_of(r), "deadline-exceeded");
  EXPECT_NE(body_of(r).at("detail").get<std::string>().find("--max-compute-seconds"),
            std::string::npos);
  EXPECT_GE(took, 0.5);
  EXPECT_LT(took, 2.0);
  EXPECT_TRUE(c.db.ids("stabilizers", 10).empty());
}

TEST(ComputeBudget, AClientThatDisconnectsStopsASynchronousStabilizer) {
  client c(with(600, 1e6));
  auto gone = std::make_shared<std::atomic<bool>>(false);
  std::thread disconnect([gone] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    *gone = true;
  });
  const auto start = clock_type::now();
  const api::response r = c.post("/api/v1/stabilizers", jacobi(150), gone);
  const double took = seconds_since(start);
  disconnect.join();
  EXPECT_EQ(r.status, 499) << r.body;
  EXPECT_EQ(slug_of(r), "client-disconnected");
  EXPECT_GE(took, 0.3);
  EXPECT_LT(took, 2.0);
}

TEST(ComputeBudget, ARunInTheBackgroundStopsAtTheDeadlineAndIsStoredAsFailed) {
  api::limits l = with(0.3);
  l.sync_budget_ms = 0;
  client c(l);
  const api::response r = c.post("/api/v1/simulations", hexagon_run(1e5, 10));
  ASSERT_EQ(r.status, 202) << r.body;
  const json doc = wait_until_done(c, location_of(r), 5.0);
  EXPECT_EQ(doc.at("status"), "failed") << doc.dump();
  EXPECT_NE(doc.at("detail").get<std::string>().find("--max-compute-seconds"), std::string::npos);
}

// The trajectory is stored a chunk at a time while the run goes; it is
// served once the run has ended (here: cancelled, with what it computed).
TEST(ComputeBudget, ARunStoresItsTrajectoryAsItGoes) {
  api::limits l;
  l.sync_budget_ms = 0;
  client c(l);
  const api::response r = c.post("/api/v1/simulations", hexagon_run(1e5, 1));  // 2,730 a chunk
  ASSERT_EQ(r.status, 202) << r.body;
  const std::string id = body_of(r).at("id");
  const auto start = clock_type::now();
  while (!c.db.trajectory_chunk_at(id, 0) && seconds_since(start) < 60) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(c.db.trajectory_chunk_at(id, 0).has_value()) << "no chunk while running";
  EXPECT_EQ(c.call("GET", location_of(r) + "/trajectory").status, 409);  // still running
  const api::response cancelled = c.call("DELETE", location_of(r));
  ASSERT_EQ(cancelled.status, 200) << cancelled.body;
  const json doc = body_of(cancelled);
  EXPECT_EQ(doc.at("status"), "cancelled");
  api::response trajectory = c.call("GET", location_of(r) + "/trajectory");
  ASSERT_EQ(trajectory.status, 200);
  const json t = json::parse(api::whole_body(trajectory)).at("t");
  EXPECT_EQ(t.size(), doc.at("samples").get<std::size_t>());
  EXPECT_GE(t.size(), 2730U);
  // Every sample on the grid, but the last may be where the run stopped.
  for (std::size_t k = 1; k + 1 < t.size(); ++k) {
    ASSERT_EQ(t[k].get<double>(), static_cast<double>(k)) << "sample " << k;
  }
  const double last = t.back().get<double>();
  EXPECT_GT(last, static_cast<double>(t.size()) - 2.0);
  EXPECT_LE(last, static_cast<double>(t.size()) - 1.0);
}

// The check of the desired formation before the run samples it 8 million
// times here (seconds): a DELETE meanwhile answers at once.
TEST(ComputeBudget, DeleteDuringThePreRunChecksAnswersPromptly) {
  api::limits l;
  l.sync_budget_ms = 0;
  l.max_samples = 3'000'000;
  l.max_sample_agents = 100'000'000;
  client c(l);
  const api::response r = c.post("/api/v1/simulations", hexagon_run(1e6, 0.5));
  ASSERT_EQ(r.status, 202) << r.body;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const auto start = clock_type::now();
  const api::response cancelled = c.call("DELETE", location_of(r));
  EXPECT_LT(seconds_since(start), 0.5);
  ASSERT_EQ(cancelled.status, 200) << cancelled.body;
  const json doc = body_of(cancelled);
  EXPECT_EQ(doc.at("status"), "cancelled");
  EXPECT_FALSE(doc.contains("summary")) << doc.dump();  // stopped before the integration
  EXPECT_EQ(body_of(c.call("GET", location_of(r))), doc);
}

// A simulation's own stabilizer has no admission step by step: its worst
// case must fit (the greedy search, unless the chain is in the paper's or
// the last-agent-first order). A stabilizer computed apart (budgeted) and
// given by id runs.
TEST(ComputeBudget, ASimulationsOwnStabilizerIsAdmittedAtItsWorstCase) {
  client c(with(30));
  const int n = 200;
  json run = {{"transform", reversed_chain(n)},
              {"formation", {{"shape", {{"kind", "regular_polygon"}, {"n", n}, {"side", 1.5}}}}},
              {"duration", 0.2},
              {"sample_interval", 0.1}};
  const auto start = clock_type::now();
  const api::response refused = c.post("/api/v1/simulations", run);
  EXPECT_LT(seconds_since(start), 1.0);
  ASSERT_EQ(refused.status, 422) << refused.body;
  EXPECT_EQ(slug_of(refused), "too-costly");
  EXPECT_NE(body_of(refused).at("detail").get<std::string>().find("stabilizer_id"),
            std::string::npos);

  // The paper's order takes the level D (given pairing) or the unit-step D
  // of the matched pairing: admitted at their cost.
  json natural = run;
  natural["transform"].erase("order");
  EXPECT_EQ(c.post("/api/v1/simulations", natural).status, 201);
  natural["pairing"] = "given";
  EXPECT_EQ(c.post("/api/v1/simulations", natural).status, 201);
  json order = json::array({n - 1});
  for (int i = 0; i < n - 1; ++i) order.push_back(i);
  run["transform"]["order"] = order;
  // The last-agent-first chain takes the unit-step D: admitted at its cost.
  EXPECT_EQ(c.post("/api/v1/simulations", run).status, 201);
  const api::response stabilizer = c.post("/api/v1/stabilizers", {{"transform", run["transform"]}});
  ASSERT_EQ(stabilizer.status, 201) << stabilizer.body;
  json by_id = run;
  by_id.erase("transform");
  by_id["stabilizer_id"] = body_of(stabilizer).at("id");
  const api::response ran = c.post("/api/v1/simulations", by_id);
  EXPECT_EQ(ran.status, 201) << ran.body;
}

// Admission fooled (a machine declared a million times faster): the
// deadline stops the greedy search of the stabilizer the simulation's setup
// computes, before anything is stored.
TEST(ComputeBudget, TheDeadlineStopsASimulationsOwnStabilizer) {
  client c(with(0.5, 1e6));
  const int n = 150;
  const json run = {
      {"transform", reversed_chain(n)},
      {"pairing", "given"},  // the greedy search: seconds at n = 150
      {"formation", {{"shape", {{"kind", "regular_polygon"}, {"n", n}, {"side", 1.5}}}}},
      {"duration", 0.2},
      {"sample_interval", 0.1}};
  const auto start = clock_type::now();
  const api::response r = c.post("/api/v1/simulations", run);
  const double took = seconds_since(start);
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(slug_of(r), "deadline-exceeded");
  EXPECT_GE(took, 0.5);
  EXPECT_LT(took, 2.0);
  EXPECT_TRUE(c.db.list("simulations", 10).items.empty());
}

// The caller's own d is verified (eigenvalues of the n×n DΦ⁻¹, seconds at
// n = 600) with no admission: with the budget spent before the check
// begins, the check stops at once.
TEST(ComputeBudget, TheDeadlineStopsTheCheckOfTheCallersGains) {
  client c(with(1e-4));
  const int n = 600;
  const json run = {
      {"transform", {{"kind", "jacobi"}, {"n", n}}},
      {"formation", {{"shape", {{"kind", "regular_polygon"}, {"n", n}, {"side", 1.5}}}}},
      {"d", json(std::vector<double>(n, 1.0))},
      {"duration", 0.2},
      {"sample_interval", 0.1}};
  // Past the check, the run's own budget would stop it: stored as failed.
  const api::response r = c.post("/api/v1/simulations", run);
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(slug_of(r), "deadline-exceeded");
  EXPECT_TRUE(c.db.list("simulations", 10).items.empty());
}

// A live stream's setup is under the deadline too: its start is refused
// with the problem, before anything is stored.
TEST(ComputeBudget, TheDeadlineStopsALiveStreamsSetup) {
  client c(with(0.5, 1e6));
  const int n = 150;
  const json run = {
      {"transform", reversed_chain(n)},
      {"pairing", "given"},  // the greedy search: seconds at n = 150
      {"formation", {{"shape", {{"kind", "regular_polygon"}, {"n", n}, {"side", 1.5}}}}},
      {"duration", 0.2},
      {"sample_interval", 0.1}};
  const auto start = clock_type::now();
  try {
    (void)api::stream::start_live(
        c.service, api::stream::start{run, std::nullopt, std::nullopt},
        std::make_shared<api::stream::pacer>(
            api::stream::pacer::settings{std::nullopt, std::nullopt, 4, 64}),
        [](const core::simulation_sample&, const core::desired_formation&, int) {},
        [](api::stream::ending) {});
    ADD_FAILURE() << "the stream started";
  } catch (const api::api_error& e) {
    EXPECT_EQ(e.status(), 422);
    EXPECT_EQ(e.slug(), "deadline-exceeded");
  }
  EXPECT_LT(seconds_since(start), 2.0);
  EXPECT_TRUE(c.db.list("simulations", 10).items.empty());
}

// The analysis stored with a transform whose inverse has a zero (0,0)
// entry takes one LU per leading block (O(n⁴), seconds at n = 300): past
// the admission, the deadline stops it.
TEST(ComputeBudget, TheDeadlineStopsTheAnalysisOfATransform) {
  const int n = 300;
  json swapped = json::array();
  for (int i = 0; i < n; ++i) {
    json row = json::array();
    for (int j = 0; j < n; ++j) row.push_back(i == j ? 1.0 : 0.0);
    swapped.push_back(row);
  }
  std::swap(swapped[0], swapped[1]);  // its own inverse, zero (0,0)
  client c(with(0.5, 1e6));
  const auto start = clock_type::now();
  const api::response r = c.post("/api/v1/transforms", {{"kind", "matrix"}, {"matrix", swapped}});
  const double took = seconds_since(start);
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(slug_of(r), "deadline-exceeded");
  EXPECT_GE(took, 0.5);
  EXPECT_LT(took, 2.0);
  EXPECT_TRUE(c.db.list("transforms", 10).items.empty());
}

TEST(ComputeBudget, TheAgentStepCapStopsARunWithItsReason) {
  api::limits l;
  l.max_agent_steps = 6 * 200;
  client c(l);
  const api::response r = c.post("/api/v1/simulations", hexagon_run(20, 0.5));
  ASSERT_EQ(r.status, 201) << r.body;
  const json doc = body_of(r);
  EXPECT_EQ(doc.at("status"), "step_limit");
  EXPECT_EQ(doc.at("summary").at("steps").get<long>() +
                doc.at("summary").at("rejected_steps").get<long>(),
            200);
  EXPECT_NE(doc.at("detail").get<std::string>().find("--max-agent-steps"), std::string::npos);
  EXPECT_EQ(body_of(c.call("GET", "/api/v1/simulations/" + doc.at("id").get<std::string>())), doc);
}

TEST(ComputeBudget, SamplesTimesAgentsAreBoundedUpFront) {
  api::limits l;
  l.max_sample_agents = 600;
  client c(l);
  EXPECT_EQ(c.post("/api/v1/simulations", hexagon_run(20, 0.5)).status, 201);    // 41 × 6 = 246
  const api::response r = c.post("/api/v1/simulations", hexagon_run(100, 0.5));  // 201 × 6
  ASSERT_EQ(r.status, 422) << r.body;
  const json problem = body_of(r);
  EXPECT_EQ(problem.at("errors").at(0).at("pointer"), "/sample_interval");
  const std::string detail = problem.at("detail");
  EXPECT_NE(detail.find("1206 sample-agents"), std::string::npos) << detail;
  EXPECT_NE(detail.find("--max-sample-agents"), std::string::npos) << detail;
  EXPECT_EQ(c.db.ids("simulations", 10).size(), 1U);  // nothing stored for the refused one
}

TEST(ComputeBudget, AClientThatDisconnectsDuringTheSyncWaitCancelsItsRun) {
  api::limits l;
  l.sync_budget_ms = 60'000;
  client c(l);
  auto gone = std::make_shared<std::atomic<bool>>(false);
  std::thread disconnect([gone] {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    *gone = true;
  });
  const auto start = clock_type::now();
  const api::response r = c.post("/api/v1/simulations", hexagon_run(1e5, 10), gone);
  const double took = seconds_since(start);
  disconnect.join();
  EXPECT_EQ(r.status, 499) << r.body;
  EXPECT_LT(took, 1.5);
  const auto ids = c.db.ids("simulations", 10);
  ASSERT_EQ(ids.size(), 1U);
  EXPECT_EQ(c.db.get("simulations", ids[0]).value().at("status"), "cancelled");
}

// A matrix transform whose inverse has a zero (0,0) entry takes the O(n⁴)
// path of the leading minors: the pivots are probed and the cost refused.
TEST(ComputeBudget, ATransformOnTheSlowPathOfItsMinorsIsRefused) {
  const int n = 120;
  json identity = json::array();
  for (int i = 0; i < n; ++i) {
    json row = json::array();
    for (int j = 0; j < n; ++j) row.push_back(i == j ? 1.0 : 0.0);
    identity.push_back(row);
  }
  json swapped = identity;  // rows 0 and 1 exchanged: its own inverse, zero (0,0)
  std::swap(swapped[0], swapped[1]);
  // On a machine taken as 100 times slower than the reference, the two
  // estimates are seconds apart, far more than reading the body takes (which
  // counts against the budget too, and is slow under a sanitizer).
  const double speed = 0.01;
  client c(with((api::cost::analysis(n, n) + api::cost::analysis(n, 0)) / 2.0 / speed, speed));
  EXPECT_EQ(c.post("/api/v1/transforms", {{"kind", "matrix"}, {"matrix", identity}}).status, 201);
  const api::response r = c.post("/api/v1/transforms", {{"kind", "matrix"}, {"matrix", swapped}});
  ASSERT_EQ(r.status, 422) << r.body;
  EXPECT_EQ(slug_of(r), "too-costly");
  EXPECT_NE(body_of(r).at("detail").get<std::string>().find("leading pivot 1"), std::string::npos);
}

namespace st = api::stream;

st::live_stream start_live(client& c, const json& run, st::pacer::settings pacing,
                           std::promise<st::ending>* ended) {
  auto clock = std::make_shared<st::pacer>(pacing);
  return st::start_live(
      c.service, st::start{run, std::nullopt, pacing.speed}, clock,
      [clock](const core::simulation_sample&, const core::desired_formation&, int) {
        clock->handed();
        clock->done();
      },
      [ended](st::ending e) {
        if (ended) ended->set_value(std::move(e));
      });
}

TEST(ComputeBudget, LiveRunsCountAgainstTheirOwnLimit) {
  api::limits l;
  l.max_live_runs = 1;
  l.max_concurrent_simulations = 1;
  l.sync_budget_ms = 0;
  client c(l);
  const st::pacer::settings paced{1.0, 30.0, 4, 64};
  (void)start_live(c, hexagon_run(600, 0.1), paced, nullptr);
  try {
    (void)start_live(c, hexagon_run(600, 0.1), paced, nullptr);
    ADD_FAILURE() << "a second live run was started";
  } catch (const api::api_error& e) {
    EXPECT_EQ(e.status(), 503);
  }
  const api::response posted = c.post("/api/v1/simulations", hexagon_run(1e5, 10));
  EXPECT_EQ(posted.status, 202) << posted.body;  // POSTed runs have their own slots
  const std::string text = c.service.metrics().prometheus_text();
  EXPECT_NE(text.find("formation_live_runs_running 1\n"), std::string::npos) << text;
  EXPECT_NE(text.find("formation_simulations_running 1\n"), std::string::npos) << text;
  c.service.jobs().cancel_all_and_join();
  EXPECT_NE(c.service.metrics().prometheus_text().find("formation_live_runs_running 0\n"),
            std::string::npos);
}

// Every running run reserves the samples × agents its duration gives; one
// that would take them all past the limit is a 503, whatever its kind.
TEST(ComputeBudget, RunsHoldSampleAgentsWithinOneLimitForAll) {
  api::limits l;
  l.sync_budget_ms = 0;
  l.max_held_sample_agents = 10'000;
  client c(l);
  const api::response first = c.post("/api/v1/simulations", hexagon_run(1e5, 100));  // 1001 × 6
  ASSERT_EQ(first.status, 202) << first.body;
  const std::string text = c.service.metrics().prometheus_text();
  EXPECT_NE(text.find("formation_sample_agents_held 6006\n"), std::string::npos) << text;
  const api::response second = c.post("/api/v1/simulations", hexagon_run(1000, 1));  // 1001 × 6
  ASSERT_EQ(second.status, 503) << second.body;
  EXPECT_EQ(slug_of(second), "busy");
  EXPECT_EQ(header(second, "Retry-After"), "1");
  EXPECT_NE(body_of(second).at("detail").get<std::string>().find("--max-held-sample-agents"),
            std::string::npos);
  EXPECT_EQ(c.db.ids("simulations", 10).size(), 1U);  // nothing stored for the refused one
  try {
    (void)start_live(c, hexagon_run(1000, 1), {1.0, 30.0, 4, 64}, nullptr);
    ADD_FAILURE() << "a live run past the limit was started";
  } catch (const api::api_error& e) {
    EXPECT_EQ(e.status(), 503);
  }
  EXPECT_EQ(c.post("/api/v1/simulations", hexagon_run(100, 1)).status, 202);  // 101 × 6 fits
  c.service.jobs().cancel_all_and_join();
  EXPECT_NE(c.service.metrics().prometheus_text().find("formation_sample_agents_held 0\n"),
            std::string::npos);
  EXPECT_EQ(c.post("/api/v1/simulations", hexagon_run(1000, 1)).status, 202);
  c.service.jobs().cancel_all_and_join();
}

// Paced at real time, 1.5 s of simulated time takes 1.5 s of wall time but
// milliseconds of computing: a 0.5 s budget does not stop it.
TEST(ComputeBudget, ALiveStreamsBudgetCountsComputingTimeNotPacedWaiting) {
  client c(with(0.5));
  std::promise<st::ending> ended;
  const auto start = clock_type::now();
  const st::live_stream live = start_live(c, hexagon_run(1.5, 0.1), {1.0, 30.0, 4, 64}, &ended);
  const st::ending e = ended.get_future().get();
  EXPECT_GE(seconds_since(start), 1.4);
  EXPECT_EQ(e.message.at("type"), "summary") << e.message.dump();
  EXPECT_EQ(body_of(c.call("GET", "/api/v1/simulations/" + live.simulation_id)).at("status"),
            "completed");
}

TEST(ComputeBudget, ALiveStreamThatComputesPastItsBudgetEndsWithTheProblem) {
  client c(with(0.3));
  std::promise<st::ending> ended;
  const st::live_stream live =
      start_live(c, hexagon_run(1e5, 10), {std::nullopt, std::nullopt, 4, 64}, &ended);
  auto future = ended.get_future();
  ASSERT_EQ(future.wait_for(std::chrono::seconds(5)), std::future_status::ready);
  const st::ending e = future.get();
  EXPECT_FALSE(e.internal_error);
  EXPECT_EQ(e.message.at("problem").at("status"), 422) << e.message.dump();
  EXPECT_EQ(e.message.at("problem").at("type"), "urn:formation:problem:deadline-exceeded");
  c.service.jobs().cancel_all_and_join();
  const json doc = body_of(c.call("GET", "/api/v1/simulations/" + live.simulation_id));
  EXPECT_EQ(doc.at("status"), "failed");
  EXPECT_EQ(doc.at("source"), "stream");
}

}  // namespace
