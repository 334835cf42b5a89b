// Sweep requests (sweep_spec.hpp): which body each run gets, and what is
// refused before anything is queued.
#include "formation/api/sweep_spec.hpp"

#include <gtest/gtest.h>

#include <set>
#include <string>

#include "formation/api/problem.hpp"

namespace {

using namespace formation;
using nlohmann::json;

json simulation() {
  return {{"transform", {{"kind", "jacobi"}, {"n", 3}}},
          {"avoidance", {{"detection_radius", 1.0}, {"avoidance_radius", 0.4}}},
          {"duration", 5}};
}

// The pointer of the 422 that reading `body` throws.
std::string refused_at(const json& body, const api::limits& bounds = {}) {
  try {
    (void)api::sweep_from_request(body, bounds);
  } catch (const api::api_error& e) {
    EXPECT_EQ(e.status(), 422) << e.what();
    return e.fields().empty() ? std::string("(no field)") : e.fields().front().pointer;
  }
  return "(accepted)";
}

TEST(SweepSpec, AGridRunsEveryCombinationTheLastPointerFastest) {
  const json body = {
      {"simulation", simulation()},
      {"grid", {{"/avoidance/avoidance_radius", {0.3, 0.4}}, {"/duration", {5, 10, 20}}}}};
  const api::sweep_spec spec = api::sweep_from_request(body, {});
  ASSERT_EQ(spec.runs(), 6);
  const double radius[] = {0.3, 0.3, 0.3, 0.4, 0.4, 0.4};
  const double duration[] = {5, 10, 20, 5, 10, 20};
  for (int i = 0; i < 6; ++i) {
    const api::sweep_spec::run run = spec.make_run(i);
    EXPECT_EQ(run.body["avoidance"]["avoidance_radius"], radius[i]) << i;
    EXPECT_EQ(run.body["duration"], duration[i]) << i;
    EXPECT_EQ(run.body["transform"], simulation()["transform"]);
    EXPECT_EQ(run.parameters,
              json({{"/avoidance/avoidance_radius", radius[i]}, {"/duration", duration[i]}}));
  }
  EXPECT_THROW((void)spec.make_run(6), std::out_of_range);
  EXPECT_THROW((void)spec.make_run(-1), std::out_of_range);
}

TEST(SweepSpec, ACountSweepDrawsEachRunFromASeedOfItsOwn) {
  json sim = simulation();
  sim["initial"] = {{"random", {{"radius", 4.0}}}};
  const json body = {{"simulation", sim}, {"count", 50}, {"seed", 7}};
  const api::sweep_spec spec = api::sweep_from_request(body, {});
  ASSERT_EQ(spec.runs(), 50);
  std::set<std::uint64_t> seeds;
  for (int i = 0; i < 50; ++i) {
    const api::sweep_spec::run run = spec.make_run(i);
    const std::uint64_t seed = run.body["initial"]["random"]["seed"];
    EXPECT_EQ(seed, api::run_seed(7, i));
    EXPECT_LT(seed, std::uint64_t{1} << 53U);
    EXPECT_EQ(run.body["initial"]["random"]["radius"], 4.0);
    EXPECT_EQ(run.parameters, json({{"seed", seed}}));
    seeds.insert(seed);
  }
  EXPECT_EQ(seeds.size(), 50u);
  EXPECT_NE(api::run_seed(8, 0), api::run_seed(7, 0));
  // The same request gives the same runs, on any server.
  EXPECT_EQ(api::sweep_from_request(body, {}).make_run(17).body, spec.make_run(17).body);
}

TEST(SweepSpec, TheStoredRequestReadsBackToTheSameRuns) {
  const json body = {{"simulation", simulation()},
                     {"grid", {{"/duration", {5, 10}}}},
                     {"convergence_threshold", 1e-4},
                     {"store_trajectories", true}};
  const api::sweep_spec spec = api::sweep_from_request(body, {});
  const api::sweep_spec again = api::sweep_from_request(spec.request(), {});
  EXPECT_EQ(again.runs(), 2);
  EXPECT_EQ(again.make_run(1).body, spec.make_run(1).body);
  EXPECT_EQ(again.convergence_threshold, 1e-4);
  EXPECT_TRUE(again.store_trajectories);
}

TEST(SweepSpec, MalformedSweepsAreRefusedNamingTheField) {
  const json sim = simulation();
  EXPECT_EQ(refused_at({{"grid", {{"/duration", {5}}}}}), "/simulation");
  EXPECT_EQ(refused_at({{"simulation", sim}}), "/grid");
  EXPECT_EQ(refused_at({{"simulation", sim}, {"grid", {{"/duration", {5}}}}, {"count", 3}}),
            "/count");
  EXPECT_EQ(refused_at({{"simulation", sim}, {"grid", json::object()}}), "/grid");
  EXPECT_EQ(refused_at({{"simulation", sim}, {"grid", {{"duration", {5}}}}}), "/grid/duration");
  EXPECT_EQ(refused_at({{"simulation", sim}, {"grid", {{"/a~2", {5}}}}}), "/grid/~1a~02");
  EXPECT_EQ(refused_at({{"simulation", sim}, {"grid", {{"/duration", json::array()}}}}),
            "/grid/~1duration");
  EXPECT_EQ(refused_at({{"simulation", sim}, {"grid", {{"/duration", {5, "ten"}}}}}),
            "/grid/~1duration/1");
  EXPECT_EQ(refused_at({{"simulation", sim}, {"grid", {{"/duration", {5}}}}, {"seed", 3}}),
            "/seed");
  EXPECT_EQ(refused_at({{"simulation", sim}, {"count", 0}}), "/count");
  EXPECT_EQ(refused_at({{"simulation", sim}, {"count", 2.5}}), "/count");
  json placed = sim;
  placed["initial"] = {{"positions", {{0, 0}, {1, 0}, {2, 0}}}};
  EXPECT_EQ(refused_at({{"simulation", placed}, {"count", 3}}), "/simulation/initial/positions");
  EXPECT_EQ(refused_at({{"simulation", sim}, {"count", 3}, {"convergence_threshold", 0}}),
            "/convergence_threshold");
  EXPECT_EQ(refused_at({{"simulation", sim}, {"count", 3}, {"trajectories", true}}),
            "/trajectories");
  EXPECT_EQ(refused_at({{"simulation", sim}, {"count", 3}, {"store_trajectories", 1}}),
            "/store_trajectories");
}

TEST(SweepSpec, RunsPastTheLimitAreRefused) {
  api::limits bounds;
  bounds.max_sweep_runs = 100;
  const json sim = simulation();
  EXPECT_EQ(refused_at({{"simulation", sim}, {"count", 101}}, bounds), "/count");
  json ten = json::array();
  for (int i = 0; i < 10; ++i) ten.push_back(1.0 + i);
  EXPECT_EQ(
      refused_at({{"simulation", sim}, {"grid", {{"/duration", ten}, {"/seed", ten}}}}, bounds),
      "(accepted)");
  EXPECT_EQ(
      refused_at({{"simulation", sim}, {"grid", {{"/duration", ten}, {"/a", ten}, {"/b", {1, 2}}}}},
                 bounds),
      "/grid");
  json nine = json::object();
  for (int i = 0; i < 9; ++i) nine["/f" + std::to_string(i)] = {1};
  EXPECT_EQ(refused_at({{"simulation", sim}, {"grid", nine}}), "/grid");
}

}  // namespace
