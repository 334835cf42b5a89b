// What a sweep's runs add up to (sweep_aggregate.hpp), against figures
// worked out by hand for a few runs, and independent of the runs' order.
#include "formation/api/sweep_aggregate.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

namespace {

using namespace formation;
using nlohmann::json;

json run(int index, double final_error, double min_distance, long collisions,
         const json& settling_time) {
  return {{"index", index},
          {"converged", final_error < 1e-3},
          {"final_error", final_error},
          {"min_distance", min_distance},
          {"collisions", collisions},
          {"settling_time", settling_time}};
}

std::vector<json> four_runs() {
  return {run(0, 1e-4, 0.5, 0, 3.0), run(1, 0.1, 0.2, 2, nullptr),
          api::sweep_run_failure(2, json::object(), "failed", "no stabilizer"),
          run(3, 2e-4, 0.9, 1, 5.0)};
}

TEST(SweepAggregate, NearestRankPicksTheCeilingRank) {
  const std::vector<double> v = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  EXPECT_EQ(api::nearest_rank(v, 0.05), 1);  // ⌈0.5⌉ = 1
  EXPECT_EQ(api::nearest_rank(v, 0.5), 5);   // ⌈5⌉ = 5
  EXPECT_EQ(api::nearest_rank(v, 0.51), 6);  // ⌈5.1⌉ = 6
  EXPECT_EQ(api::nearest_rank(v, 0.95), 10);
  EXPECT_EQ(api::nearest_rank({4.0}, 0.05), 4);
}

TEST(SweepAggregate, CountsAndDistributionsOfAFewRuns) {
  const json a = api::sweep_aggregate(four_runs());
  EXPECT_EQ(a["runs"], 4);
  EXPECT_EQ(a["converged"], 2);
  EXPECT_EQ(a["converged_fraction"], 0.5);
  EXPECT_EQ(a["failed"], 1);
  EXPECT_EQ(a["runs_with_collisions"], 2);
  EXPECT_EQ(a["collisions"], 3);
  EXPECT_EQ(a["unsettled"], 1);
  // min distances 0.2, 0.5, 0.9: ranks ⌈0.15⌉ = 1, ⌈1.5⌉ = 2, ⌈2.85⌉ = 3
  EXPECT_EQ(a["min_distance"],
            json({{"min", 0.2}, {"p5", 0.2}, {"p50", 0.5}, {"p95", 0.9}, {"max", 0.9}}));
  EXPECT_EQ(a["settling_time"],
            json({{"min", 3.0}, {"p5", 3.0}, {"p50", 3.0}, {"p95", 5.0}, {"max", 5.0}}));
  EXPECT_EQ(a["final_error"]["max"], 0.1);
  // 20 bins of width 0.035 over [0.2, 0.9]: 0.5 falls in bin ⌊0.3/0.035⌋ = 8
  const json& h = a["min_distance_histogram"];
  ASSERT_EQ(h["counts"].size(), 20u);
  ASSERT_EQ(h["edges"].size(), 21u);
  EXPECT_EQ(h["counts"][0], 1);
  EXPECT_EQ(h["counts"][8], 1);
  EXPECT_EQ(h["counts"][19], 1);
  EXPECT_DOUBLE_EQ(h["edges"][20].get<double>(), 0.9);
}

TEST(SweepAggregate, NoRunsGiveNoDistributions) {
  const json a = api::sweep_aggregate({});
  EXPECT_EQ(a["runs"], 0);
  EXPECT_TRUE(a["converged_fraction"].is_null());
  EXPECT_TRUE(a["min_distance"].is_null());
  EXPECT_TRUE(a["min_distance_histogram"].is_null());
}

TEST(SweepAggregate, TheOrderOfTheRunsDoesNotMatter) {
  std::mt19937 random(20261223);  // fixed seed
  std::vector<json> runs;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    runs.push_back(run(i, u(random) * 2e-3, 0.3 + u(random), i % 7 == 0 ? 1 : 0,
                       u(random) < 0.1 ? json(nullptr) : json(10 * u(random))));
  }
  const json expected = api::sweep_aggregate(runs);
  for (int shuffle = 0; shuffle < 5; ++shuffle) {
    std::shuffle(runs.begin(), runs.end(), random);
    EXPECT_EQ(api::sweep_aggregate(runs), expected);
  }
}

}  // namespace
