// Swap through the centre (the acceptance scenario): n agents on a circle, each
// sent to its antipode, so every straight path crosses the centre at once.
// Distances are checked from the returned samples by the test itself.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

#include "formation/core/simulation.hpp"
#include "formation/core/stabilizer.hpp"

namespace {

using namespace formation::core;

constexpr double detection = 1.0;
constexpr double avoidance = 0.4;

// Neighbours on the circle 2R apart: every pair starts outside R.
cvector circle(int n) {
  const double radius = n * detection / std::numbers::pi;
  cvector z(n);
  for (int i = 0; i < n; ++i) z(i) = std::polar(radius, 2.0 * std::numbers::pi * i / n);
  return z;
}

desired_formation antipodes(const cvector& start) {
  return {cvector(-start), time_function::constant(1.0), {}, {}, {}};
}

double brute_min_distance(const cvector& z) {
  double best = INFINITY;
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    for (Eigen::Index j = i + 1; j < z.size(); ++j) best = std::min(best, std::abs(z(i) - z(j)));
  }
  return best;
}

struct swap_outcome {
  simulation_result result;
  std::set<int> off_goal;  // agents farther than the tolerance at the end, found by the test
};

// Runs the swap with avoidance and checks what must hold whatever the gains:
// no pair ever within r (in the samples, by brute force, and in the
// summary, which also watches between samples), and exactly the agents
// that did not arrive reported, each with a reason.
swap_outcome run_swap(const transform& phi, const cvector& d, int n) {
  const cvector start = circle(n);
  const formation_dynamics dyn(phi, d, antipodes(start), avoidance_radii(detection, avoidance));
  simulation_options options;
  options.duration = 60.0;
  options.sample_interval = 0.05;
  options.absolute_tolerance = options.relative_tolerance = 1e-7;
  swap_outcome out{simulate(dyn, {start, std::nullopt}, options), {}};
  const simulation_result& r = out.result;
  EXPECT_EQ(r.summary.stop, stop_reason::completed);

  double seen = INFINITY;
  for (const simulation_sample& s : r.samples) seen = std::min(seen, brute_min_distance(s.z));
  EXPECT_GT(seen, avoidance);
  EXPECT_GT(r.summary.min_distance, avoidance);
  EXPECT_LE(r.summary.min_distance, seen);
  EXPECT_EQ(r.summary.collisions, 0);
  EXPECT_GT(r.summary.avoidance_events, 0);  // they did have to avoid each other

  const cvector& end = r.samples.back().z;
  for (int i = 0; i < n; ++i) {
    if (std::abs(end(i) + start(i)) > options.settling_tolerance) out.off_goal.insert(i);
  }
  std::set<int> reported;
  for (const agent_shortfall& s : r.summary.off_goal) {
    reported.insert(s.agent);
    EXPECT_FALSE(s.reason.empty());
    EXPECT_NEAR(s.distance, std::abs(end(s.agent) + start(s.agent)), 1e-12);
  }
  EXPECT_EQ(reported, out.off_goal);
  std::cout << "n = " << n << ": " << n - static_cast<int>(out.off_goal.size()) << " of " << n
            << " arrived, min distance " << r.summary.min_distance << ", steps " << r.summary.steps
            << ", avoidance events " << r.summary.avoidance_events << "\n";
  if (!r.summary.off_goal.empty())
    std::cout << "  e.g. " << r.summary.off_goal.front().reason << "\n";
  return out;
}

class swap_through_centre : public ::testing::TestWithParam<int> {};

// The paper's chain order. Rate 5, no polish. In 60 s runs at rate 1
// the dense, strongly non-normal gain passes every avoidance manoeuvre on to
// the whole swarm and from n = 16 (polished D) or 24 (unpolished) the swarm
// keeps moving instead of settling; at rate 5 tracking dominates and n ≤ 24
// settle, while n = 32 still does not — and says so.
TEST_P(swap_through_centre, NaturalChainAvoidsAndExplainsWhoDidNotArrive) {
  const int n = GetParam();
  const transform phi = transform::jacobi(n);
  stabilizer_options options;
  options.rate = 5.0;
  options.polish = false;
  const swap_outcome out =
      run_swap(phi, std::get<single_stabilizer>(stabilize_single(phi, options)).d, n);
  if (n <= 16) {
    EXPECT_TRUE(out.off_goal.empty()) << out.off_goal.size() << " agents did not arrive";
  }
}

// The chain started with the last agent (transform.hpp): the same agents,
// each Jacobi coordinate driven by the agent it introduces. With the default
// stabilizer at rate 1, every agent arrives.
TEST_P(swap_through_centre, LastAgentFirstChainBringsEveryAgentToItsGoal) {
  const int n = GetParam();
  const transform phi = transform::jacobi(n, {}, transform::last_agent_first(n));
  stabilizer_options options;
  options.rate = 1.0;
  const swap_outcome out =
      run_swap(phi, std::get<single_stabilizer>(stabilize_single(phi, options)).d, n);
  EXPECT_TRUE(out.off_goal.empty()) << out.off_goal.size() << " agents did not arrive";
}

INSTANTIATE_TEST_SUITE_P(Circle, swap_through_centre, ::testing::Values(6, 8, 12, 16, 24, 32));

}  // namespace

namespace {

// Without avoidance the collisions are reported. Φ = I, D = I: every agent
// follows z_i(t) = z_i(0)(2e^{−t} − 1), so all n(n−1)/2 pairs meet at the
// centre at t = ln 2 (worked out here, not by the code). Fixed RK4 steps of
// 0.2 jump from t = 0.6 to 0.8, over the meeting: the far pairs are farther
// than r at both ends of that step, and only the check along the step
// (closest approach of the straight segments) can see them pass.
TEST(SwapThroughCentre, WithoutAvoidanceEveryPassingPairIsACollision) {
  for (const int n : {16, 32}) {  // radius n/π: far pairs ≥ 0.5 apart at t = 0.6 and 0.8
    const cvector start = circle(n);
    const formation_dynamics dyn(transform::from_matrix(cmatrix::Identity(n, n)), cvector::Ones(n),
                                 antipodes(start));
    simulation_options options;
    options.duration = 10.0;
    options.sample_interval = 0.2;
    options.method = integration_method::rk4;
    options.fixed_step = 0.2;
    options.collision_radius = avoidance;
    const simulation_result r = simulate(dyn, {start, std::nullopt}, options);
    long sampled_pairs_inside = 0;  // pairs inside r at some sample (= step end)
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) {
        bool inside = false;
        for (const simulation_sample& s : r.samples)
          inside |= std::abs(s.z(i) - s.z(j)) <= avoidance;
        sampled_pairs_inside += inside ? 1 : 0;
      }
    }
    EXPECT_LT(sampled_pairs_inside, n * (n - 1) / 2) << "n = " << n;
    EXPECT_EQ(r.summary.collisions, n * (n - 1) / 2) << "n = " << n;
    EXPECT_LT(r.summary.min_distance, 1e-9);
    EXPECT_NEAR(r.summary.min_distance_time, std::log(2.0), 0.1);
    ASSERT_FALSE(r.summary.warnings.empty());
  }
}

// The Jacobi swap without avoidance: the contacts the test sees in the
// samples are among those the summary counts.
TEST(SwapThroughCentre, WithoutAvoidanceTheJacobiSwapReportsWhatTheSamplesShow) {
  const int n = 24;
  const transform phi = transform::jacobi(n);
  const cvector start = circle(n);
  stabilizer_options gains;
  gains.rate = 5.0;
  gains.polish = false;
  const formation_dynamics dyn(phi, std::get<single_stabilizer>(stabilize_single(phi, gains)).d,
                               antipodes(start));
  simulation_options options;
  options.duration = 20.0;
  options.sample_interval = 0.01;
  options.collision_radius = avoidance;
  const simulation_result r = simulate(dyn, {start, std::nullopt}, options);
  long sampled_pairs_inside = 0;  // pairs inside r at some sample (a lower bound)
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      bool inside = false;
      for (const simulation_sample& s : r.samples) inside |= std::abs(s.z(i) - s.z(j)) <= avoidance;
      sampled_pairs_inside += inside ? 1 : 0;
    }
  }
  EXPECT_GT(sampled_pairs_inside, 0);
  EXPECT_GE(r.summary.collisions, sampled_pairs_inside);
  EXPECT_LE(r.summary.min_distance, avoidance);
}

}  // namespace
