// The integrator on the paper's scenario and on cases whose answer is known
// without the code: exponential decay at the spectral rate, the two domains
// agreeing (docs/mathematics.md §6), collisions reported when avoidance is off.
#include "formation/core/simulation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <unsupported/Eigen/MatrixFunctions>

#include "formation/core/double_integrator.hpp"
#include "formation/core/stabilizer.hpp"
#include "simulation_parts.hpp"
#include "support/matrix_near.hpp"
#include "support/test_support.hpp"

namespace {

using namespace formation::core;
using formation::test::reference_eigenvalues;

cvector stabilizer_with_rate(const transform& phi, double rate, bool polish = true) {
  stabilizer_options options;
  options.rate = rate;
  options.polish = polish;
  auto result = stabilize_single(phi, options);
  return std::get<single_stabilizer>(result).d;
}

// Six agents on a line at x = 0, 1.5, …, 7.5 below the formation: pairwise
// distances start above R = 1.
cvector line_start() {
  cvector z(6);
  for (int i = 0; i < 6; ++i) z(i) = complex(1.5 * i - 3.0, -4.0);
  return z;
}

// Jacobi n = 6 at rate 1 tracking the paper's hexagon, no avoidance.
formation_dynamics jacobi_hexagon() {
  const transform phi = transform::jacobi(6);
  return {phi, stabilizer_with_rate(phi, 1.0), desired_formation::paper_hexagon(2.0)};
}

TEST(Simulation, PaperScenarioTracksAndAgreesAcrossDomains) {
  const transform phi = transform::paper_hexagon();
  const desired_formation want = desired_formation::paper_hexagon(2.0);
  // The unpolished D: the polish maximises ρ by clustering the slowest
  // eigenvalues into a nearly defective block, whose t³e^{−t}-like transient
  // still leaves more than the final-error bound below (1e-5) at t = 20 from
  // this start; the unpolished D settles far under it.
  const formation_dynamics dyn(phi, stabilizer_with_rate(phi, 1.0, false), want,
                               avoidance_radii(1.0, 0.4));
  simulation_options options;
  options.duration = 20.0;
  options.sample_interval = 0.5;
  options.absolute_tolerance = options.relative_tolerance = 1e-10;
  const simulation_result in_z = simulate(dyn, {line_start(), std::nullopt}, options);
  options.domain = simulation_domain::xi;
  const simulation_result in_xi = simulate(dyn, {line_start(), std::nullopt}, options);

  ASSERT_EQ(in_z.samples.size(), in_xi.samples.size());
  ASSERT_EQ(in_z.samples.size(), 41u);
  for (std::size_t k = 0; k < in_z.samples.size(); ++k) {
    const cvector& a = in_z.samples[k].z;
    EXPECT_MATRIX_NEAR(in_xi.samples[k].z, a, 1e-6 * a.norm()) << "t = " << in_z.samples[k].t;
  }
  EXPECT_LT(in_z.summary.final_error, 1e-5);
  EXPECT_GT(in_z.summary.min_distance, 0.4);
  EXPECT_EQ(in_z.summary.collisions, 0);
  EXPECT_GT(in_z.summary.steps, 0);
  ASSERT_TRUE(in_z.summary.settling_time.has_value());
  EXPECT_LT(*in_z.summary.settling_time, 20.0);
}

// Without avoidance ξ_e obeys ξ̇_e = −DΦ⁻¹ξ_e; for a D whose spectrum is
// known (upper-triangular A in the ξ coordinates... here: the Jacobi
// transform and a stabilizer scaled to min Re λ = 1), log‖ξ − ξ_d‖ falls at
// about rate 1. Clustered eigenvalues add polynomial factors, hence 25 %.
TEST(Simulation, ErrorDecaysAtTheSpectralRate) {
  const transform phi = transform::jacobi(6);
  const desired_formation want = desired_formation::paper_hexagon(2.0);
  const formation_dynamics dyn(phi, stabilizer_with_rate(phi, 1.0), want);
  simulation_options options;
  options.duration = 20.0;
  options.sample_interval = 1.0;
  options.absolute_tolerance = options.relative_tolerance = 1e-12;
  const simulation_result r = simulate(dyn, {line_start(), std::nullopt}, options);
  const double e5 = r.samples[5].error;
  const double e15 = r.samples[15].error;
  const double slope = std::log(e15 / e5) / 10.0;
  EXPECT_NEAR(slope, -1.0, 0.25) << "errors " << e5 << " -> " << e15;
}

// The double integrator's error state [e; ė] follows e^{Mt} with
// M = [[0, I], [−K_p, −γK_p]] (docs/mathematics.md §2), from a start with
// velocities, without avoidance. (The single integrator's e^{−K_z t} is
// checked with a pairing in pairing_test.cpp.)
TEST(Simulation, DoubleIntegratorErrorIsTheMatrixExponentialOfTheLoop) {
  const transform phi = transform::jacobi(5);
  const cvector d1 = stabilizer_with_rate(phi, 1.0, false);
  const double gamma =
      3.0 * gamma_min(reference_eigenvalues(cmatrix(d1.asDiagonal() * phi.inverse()))) + 1.0;
  const cvector d2 = gamma * d1;
  const formation_dynamics dyn(phi, d1, desired_formation::regular_polygon(5, 1.5), std::nullopt,
                               d2);
  const Eigen::Index n = 5;
  const cmatrix kp = phi.inverse() * d1.asDiagonal();
  cmatrix m = cmatrix::Zero(2 * n, 2 * n);
  m.topRightCorner(n, n) = cmatrix::Identity(n, n);
  m.bottomLeftCorner(n, n) = -kp;
  m.bottomRightCorner(n, n) = -gamma * kp;
  cvector start(n);
  cvector velocity(n);
  for (int i = 0; i < n; ++i) {
    start(i) = complex(2.0 * i - 4.0, std::sin(i) - 3.0);
    velocity(i) = complex(0.5 * std::cos(i), -0.25 * i);
  }
  const formation_state at0 = dyn.desired().desired(0.0);
  cvector x0(2 * n);
  x0 << start - at0.position, velocity - at0.velocity;
  simulation_options options;
  options.duration = 6.0;
  options.sample_interval = 0.5;
  options.absolute_tolerance = options.relative_tolerance = 1e-11;
  const simulation_result r = simulate(dyn, {start, velocity}, options);
  ASSERT_EQ(r.samples.size(), 13u);
  for (const auto& sample : r.samples) {
    const cvector expected = (cmatrix(m * sample.t).exp() * x0).eval();
    const formation_state want = dyn.desired().desired(sample.t);
    EXPECT_MATRIX_NEAR(cvector(sample.z - want.position), cvector(expected.head(n)),
                       1e-7 * x0.norm())
        << "t = " << sample.t;
    EXPECT_MATRIX_NEAR(cvector(sample.velocity - want.velocity), cvector(expected.tail(n)),
                       1e-7 * x0.norm())
        << "t = " << sample.t;
  }
}

// The per-step scan sees a pair pass through each other between two states
// (tunnelling), with the closest approach where the straight segments meet.
TEST(SimulationParts, TheProximityScanCatchesAPairThatSwapsWithinOneStep) {
  simulation_options options;
  detail::proximity_scan scan(avoidance_radii(1.0, 0.4), options);
  ASSERT_TRUE(scan.watching());
  cvector from(3);
  from << complex(-2.0, 0.0), complex(2.0, 0.1), complex(0.0, 50.0);
  cvector to(3);
  to << complex(2.0, 0.0), complex(-2.0, 0.1), complex(0.0, 50.0);
  const detail::closest_approach a = scan.scan(from, to);
  EXPECT_TRUE(a.crossed);
  EXPECT_NEAR(a.distance, 0.1, 1e-12);
  EXPECT_NEAR(a.fraction, 0.5, 1e-12);
  simulation_summary summary;
  summary.min_distance = std::numeric_limits<double>::infinity();
  scan.commit(1.0, 1.5, a, summary);
  EXPECT_EQ(summary.collisions, 1);
  EXPECT_EQ(summary.avoidance_events, 1);
  EXPECT_NEAR(summary.min_distance_time, 1.25, 1e-12);
  // The same contact in the next step is not a new one.
  scan.commit(1.5, 2.0, scan.scan(to, to), summary);
  EXPECT_EQ(summary.collisions, 1);
  // A pair that stays outside r does not cross, however close to r it comes.
  cvector near(2);
  near << complex(0.0, 0.0), complex(0.41, 0.0);
  cvector base(2);
  base << complex(0.0, 0.0), complex(0.9, 0.0);
  EXPECT_FALSE(scan.scan(base, near).crossed);
}

// Without a radius there is nothing to watch; with collision_radius alone
// contacts are counted but there is no barrier to cross.
TEST(SimulationParts, TheScanWatchesOnlyWhenThereIsARadius) {
  simulation_options options;
  EXPECT_FALSE(detail::proximity_scan(std::nullopt, options).watching());
  options.collision_radius = 0.5;
  detail::proximity_scan counting(std::nullopt, options);
  ASSERT_TRUE(counting.watching());
  cvector from(2);
  from << complex(-1.0, 0.0), complex(1.0, 0.0);
  cvector to(2);
  to << complex(1.0, 0.0), complex(-1.0, 0.0);
  const detail::closest_approach a = counting.scan(from, to);
  EXPECT_FALSE(a.crossed);
  simulation_summary summary;
  summary.min_distance = std::numeric_limits<double>::infinity();
  counting.commit(0.0, 1.0, a, summary);
  EXPECT_EQ(summary.collisions, 1);
  EXPECT_EQ(summary.avoidance_events, 0);
}

TEST(Simulation, CollisionsAreReportedWithoutAvoidanceAndAvoidedWithIt) {
  // Agents on the real axis sent to the mirrored order: a real Φ and a real
  // D keep every position real, so without avoidance neighbours must pass
  // through each other (z_j − z_i changes sign); with it they must not.
  const int n = 6;
  const transform phi = transform::jacobi(n);
  cvector start(n);
  cvector goal(n);
  for (int i = 0; i < n; ++i) {
    start(i) = complex(2.0 * i, 0.0);
    goal(i) = complex(2.0 * (n - 1 - i), 0.0);
  }
  const desired_formation want(goal, time_function::constant(1.0), {}, {}, {});
  const cvector d = stabilizer_with_rate(phi, 1.0);
  simulation_options options;
  options.duration = 15.0;
  options.sample_interval = 0.01;
  const formation_dynamics free_run(phi, d, want);
  const simulation_result crossing = simulate(free_run, {start, std::nullopt}, options);
  EXPECT_LT(crossing.summary.min_distance, 0.4);

  const formation_dynamics avoiding(phi, d, want, avoidance_radii(1.0, 0.4));
  const simulation_result safe = simulate(avoiding, {start, std::nullopt}, options);
  EXPECT_GT(safe.summary.min_distance, 0.4);
  EXPECT_EQ(safe.summary.collisions, 0);
  EXPECT_GT(safe.summary.final_error, 1.0);  // in one dimension nobody can get past
}

TEST(Simulation, FixedStepRk4AgreesWithDormandPrince) {
  const transform phi = transform::jacobi(6);
  const formation_dynamics dyn(phi, stabilizer_with_rate(phi, 1.0),
                               desired_formation::paper_hexagon(2.0), avoidance_radii(1.0, 0.4));
  simulation_options options;
  options.duration = 5.0;
  options.sample_interval = 0.5;
  const simulation_result adaptive = simulate(dyn, {line_start(), std::nullopt}, options);
  options.method = integration_method::rk4;
  options.fixed_step = 1e-3;
  const simulation_result fixed = simulate(dyn, {line_start(), std::nullopt}, options);
  EXPECT_MATRIX_NEAR(fixed.samples.back().z, adaptive.samples.back().z, 1e-6);
  EXPECT_EQ(fixed.summary.steps, 5000);
}

TEST(Simulation, CallbackStopsTheRun) {
  const formation_dynamics dyn = jacobi_hexagon();
  simulation_options options;
  options.duration = 10.0;
  options.sample_interval = 1.0;
  const simulation_result r = simulate(dyn, {line_start(), std::nullopt}, options,
                                       [](const simulation_sample& s) { return s.t < 3.0; });
  EXPECT_EQ(r.summary.stop, stop_reason::callback);
  EXPECT_EQ(r.samples.back().t, 3.0);
}

TEST(Simulation, BadOptionsArePreconditionErrors) {
  const transform phi = transform::jacobi(6);
  const formation_dynamics dyn(phi, cvector::Ones(6), desired_formation::paper_hexagon(2.0));
  simulation_options options;
  options.absolute_tolerance = 0.0;
  EXPECT_EQ(formation::test::catch_precondition([&] {
              (void)simulate(dyn, {line_start(), std::nullopt}, options);
            }).field,
            "tolerance");
  options = {};
  options.sample_interval = 1e-9;
  EXPECT_EQ(formation::test::catch_precondition([&] {
              (void)simulate(dyn, {line_start(), std::nullopt}, options);
            }).field,
            "sample_interval");
  options = {};
  EXPECT_EQ(formation::test::catch_precondition([&] {
              (void)simulate(dyn, {cvector::Ones(5), std::nullopt}, options);
            }).field,
            "initial/positions");
  cvector not_finite = line_start();
  not_finite(2) = complex(std::numeric_limits<double>::quiet_NaN(), 0.0);
  EXPECT_EQ(formation::test::catch_precondition([&] {
              (void)simulate(dyn, {not_finite, std::nullopt}, options);
            }).field,
            "initial/positions/2");
  options.duration = 2e6;
  options.sample_interval = 100.0;
  EXPECT_EQ(formation::test::catch_precondition([&] {
              (void)simulate(dyn, {line_start(), std::nullopt}, options);
            }).field,
            "duration");
  options = {};
  options.collision_radius = -1.0;
  EXPECT_EQ(formation::test::catch_precondition([&] {
              (void)simulate(dyn, {line_start(), std::nullopt}, options);
            }).field,
            "collision_radius");
  options = {};
  options.max_steps = 0;
  EXPECT_EQ(formation::test::catch_precondition([&] {
              (void)simulate(dyn, {line_start(), std::nullopt}, options);
            }).field,
            "max_steps");
}

}  // namespace

namespace {

// docs/mathematics.md §3: the double integrator converges for γ > γ_min and not below.
TEST(Simulation, DoubleIntegratorConvergesAboveGammaMinAndDivergesBelow) {
  const transform phi = transform::jacobi(6);
  const auto result = stabilize_double(phi);
  const auto& s = std::get<double_stabilizer>(result);
  ASSERT_GT(s.gamma_min, 0.0);  // D₁Φ⁻¹ has complex eigenvalues here
  const desired_formation want = desired_formation::paper_hexagon(2.0);
  simulation_options options;
  options.duration = 60.0;
  options.sample_interval = 1.0;
  for (const double factor : {2.0, 0.5}) {
    const double gamma = factor * s.gamma_min;
    const formation_dynamics dyn(phi, s.d1.d, want, std::nullopt, cvector(gamma * s.d1.d));
    const simulation_result r = simulate(dyn, {line_start(), cvector::Zero(6)}, options);
    if (factor > 1.0) {
      EXPECT_EQ(r.summary.stop, stop_reason::completed);
      EXPECT_LT(r.summary.final_error, 1e-2 * r.samples.front().error);
    } else {
      // below γ_min a closed-loop eigenvalue has Re > 0: the error grows
      EXPECT_GT(r.samples.back().error, r.samples.front().error);
    }
  }
}

TEST(Simulation, DivergenceIsDetectedAndStopsTheRun) {
  // a destabilizing D (−D of a stabilizer): every error mode grows like e^{t}
  const transform phi = transform::jacobi(6);
  const formation_dynamics dyn(phi, cvector(-stabilizer_with_rate(phi, 1.0)),
                               desired_formation::paper_hexagon(2.0));
  simulation_options options;
  options.duration = 100.0;
  options.sample_interval = 1.0;
  const simulation_result r = simulate(dyn, {line_start(), std::nullopt}, options);
  EXPECT_EQ(r.summary.stop, stop_reason::diverged);
  EXPECT_LT(r.samples.back().t, 100.0);
  ASSERT_FALSE(r.summary.warnings.empty());
  EXPECT_NE(r.summary.warnings.back().find("diverged"), std::string::npos);
}

TEST(Simulation, ShrinkingFormationIsAcceptedWithAWarning) {
  // s(t) = 2 sin(0.5 t) passes through 0: the desired distances fall below r
  const desired_formation want(desired_formation::regular_polygon(6, 1.0).basis_points(),
                               time_function::sine(0.0, 2.0, 0.5, 0.0), {},
                               time_function::linear(0.0, 1.0), {});
  const transform phi = transform::jacobi(6);
  const formation_dynamics dyn(phi, stabilizer_with_rate(phi, 1.0), want,
                               avoidance_radii(1.0, 0.4));
  simulation_options options;
  options.duration = 8.0;
  options.sample_interval = 0.5;
  const simulation_result r = simulate(dyn, {line_start(), std::nullopt}, options);
  ASSERT_FALSE(r.summary.warnings.empty());
  EXPECT_NE(r.summary.warnings.front().find("desired formation"), std::string::npos);
}

// The warning fires at the detection radius R, where the potential starts
// to act: a hexagon of side 0.8 lies between r = 0.4 and R = 1 (warned),
// one of side 1.5 beyond R (not warned).
TEST(Simulation, DesiredPairsCloserThanTheDetectionRadiusAreWarned) {
  const transform phi = transform::jacobi(6);
  for (const auto& [side, warned] : {std::pair{0.8, true}, std::pair{1.5, false}}) {
    const desired_formation want(desired_formation::regular_polygon(6, side).basis_points(),
                                 time_function::constant(1.0), {}, time_function::linear(0.0, 1.0),
                                 {});
    const formation_dynamics dyn(phi, stabilizer_with_rate(phi, 1.0), want,
                                 avoidance_radii(1.0, 0.4));
    simulation_options options;
    options.duration = 2.0;
    options.sample_interval = 0.5;
    const simulation_result r = simulate(dyn, {line_start(), std::nullopt}, options);
    const bool found = std::any_of(
        r.summary.warnings.begin(), r.summary.warnings.end(),
        [](const std::string& w) { return w.find("detection radius 1") != std::string::npos; });
    EXPECT_EQ(found, warned) << "side " << side;
  }
}

TEST(Simulation, RandomPositionsAreSeededSeparatedAndInTheDisc) {
  const cvector a = random_positions(30, 7, 5.0, 0.5, complex(1.0, -1.0));
  const cvector b = random_positions(30, 7, 5.0, 0.5, complex(1.0, -1.0));
  EXPECT_MATRIX_NEAR(a, b, 0.0);
  EXPECT_GT((a - random_positions(30, 8, 5.0, 0.5, complex(1.0, -1.0))).norm(), 0.0);
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    EXPECT_LE(std::abs(a(i) - complex(1.0, -1.0)), 5.0);
    for (Eigen::Index j = i + 1; j < a.size(); ++j) EXPECT_GT(std::abs(a(i) - a(j)), 0.5);
  }
  // 100 agents 1 apart cannot fit in a disc of radius 2; each refusal
  // names the function's own parameter
  using formation::test::catch_precondition;
  EXPECT_EQ(catch_precondition([] { (void)random_positions(100, 1, 2.0, 1.0); }).field, "radius");
  EXPECT_EQ(catch_precondition([] { (void)random_positions(3, 1, -2.0, 1.0); }).field, "radius");
  EXPECT_EQ(catch_precondition([] { (void)random_positions(3, 1, 2.0, -1.0); }).field,
            "min_separation");
}

}  // namespace

namespace {

TEST(Simulation, StepLimitEndsTheRunWithAPartialResultAndSaysSo) {
  const formation_dynamics dyn = jacobi_hexagon();
  simulation_options options;
  options.duration = 10.0;
  options.sample_interval = 1.0;
  options.method = integration_method::rk4;
  options.fixed_step = 0.01;  // 1000 steps would be needed
  options.max_steps = 250;
  const simulation_result r = simulate(dyn, {line_start(), std::nullopt}, options);
  EXPECT_EQ(r.summary.stop, stop_reason::step_limit);
  EXPECT_EQ(r.summary.steps, 250);
  EXPECT_NEAR(r.samples.back().t, 2.5, 1e-9);  // the state reached, sampled
  ASSERT_FALSE(r.summary.warnings.empty());
  EXPECT_NE(r.summary.warnings.front().find("step limit of 250"), std::string::npos);
  ASSERT_FALSE(r.summary.off_goal.empty());
  EXPECT_NE(r.summary.off_goal.front().reason.find("step limit"), std::string::npos);
}

TEST(Simulation, ProgressIsReportedEveryThousandStepsAndCanCancel) {
  const formation_dynamics dyn = jacobi_hexagon();
  simulation_options options;
  options.duration = 50.0;
  options.sample_interval = 50.0;  // no sample between start and end
  options.method = integration_method::rk4;
  options.fixed_step = 0.01;
  std::vector<std::pair<double, long>> calls;
  const simulation_result full =
      simulate(dyn, {line_start(), std::nullopt}, options, {}, [&](double t, long steps) {
        calls.emplace_back(t, steps);
        return true;
      });
  ASSERT_EQ(calls.size(), 5u);  // 5000 steps
  for (std::size_t k = 0; k < calls.size(); ++k) {
    EXPECT_EQ(calls[k].second, 1000 * static_cast<long>(k + 1));
    EXPECT_NEAR(calls[k].first, 10.0 * static_cast<double>(k + 1), 1e-9);
  }
  EXPECT_EQ(full.summary.stop, stop_reason::completed);

  const simulation_result cancelled = simulate(dyn, {line_start(), std::nullopt}, options, {},
                                               [](double t, long) { return t < 25.0; });
  EXPECT_EQ(cancelled.summary.stop, stop_reason::callback);
  EXPECT_EQ(cancelled.summary.steps, 3000);
  EXPECT_NEAR(cancelled.samples.back().t, 30.0, 1e-9);
}

// Two agents sent to goals 0.7 apart, inside R = 1 but outside r = 0.4:
// the pair enters the detection radius once and stays (one avoidance event,
// no collision); it settles where avoidance and tracking balance.
TEST(Simulation, AvoidanceEventsCountPairsEnteringTheDetectionRadius) {
  const transform phi = transform::jacobi(2);
  cvector start(2);
  start << complex(-3.0, 0.0), complex(3.0, 0.0);
  cvector goal(2);
  goal << complex(-0.35, 0.0), complex(0.35, 0.0);
  const formation_dynamics dyn(phi, stabilizer_with_rate(phi, 1.0),
                               desired_formation(goal, time_function::constant(1.0), {}, {}, {}),
                               avoidance_radii(1.0, 0.4));
  simulation_options options;
  options.duration = 30.0;
  options.sample_interval = 0.5;
  const simulation_result r = simulate(dyn, {start, std::nullopt}, options);
  EXPECT_EQ(r.summary.avoidance_events, 1);
  EXPECT_EQ(r.summary.collisions, 0);
  const double gap = std::abs(r.samples.back().z(0) - r.samples.back().z(1));
  EXPECT_GT(gap, 0.7);  // pushed apart beyond the goal distance
  EXPECT_LT(gap, 1.0);
  // At rest K_z e = u_a, so e = D⁻¹Φ u_a; u_a = (−f, f) has mean 0 and Φ's
  // last row is the mean: agent 1's error vanishes, agent 0 takes it all.
  ASSERT_EQ(r.summary.off_goal.size(), 1u);
  EXPECT_EQ(r.summary.off_goal.front().agent, 0);
  EXPECT_NE(r.summary.off_goal.front().reason.find("held off by collision avoidance"),
            std::string::npos);
}

}  // namespace

namespace {

// A destabilizing D and one sample at the very end: the state overflows
// long before the sample check could see it (e^{t} passes 1e308 near
// t = 710); the run stops as diverged instead of failing inside the
// avoidance grid or returning infinities.
TEST(Simulation, OverflowBetweenSamplesIsADivergence) {
  const transform phi = transform::jacobi(6);
  const formation_dynamics dyn(phi, cvector(-stabilizer_with_rate(phi, 1.0)),
                               desired_formation::paper_hexagon(2.0), avoidance_radii(1.0, 0.4));
  simulation_options options;
  options.duration = 5000.0;
  options.sample_interval = 5000.0;
  options.method = integration_method::rk4;
  options.fixed_step = 0.5;
  const simulation_result r = simulate(dyn, {line_start(), std::nullopt}, options);
  EXPECT_EQ(r.summary.stop, stop_reason::diverged);
  EXPECT_LT(r.samples.back().t, 1000.0);
  EXPECT_TRUE(r.samples.back().z.allFinite());
  ASSERT_FALSE(r.summary.warnings.empty());
  EXPECT_NE(r.summary.warnings.front().find("overflowed"), std::string::npos);
}

}  // namespace

namespace {

// Continuing from t = 5 with the state reached there gives the run 0 → 10.
TEST(Simulation, ARunContinuesFromItsStartTime) {
  const formation_dynamics dyn = jacobi_hexagon();
  simulation_options options;
  options.method = integration_method::rk4;
  options.fixed_step = 1e-3;
  options.sample_interval = 0.5;
  options.duration = 10.0;
  const simulation_result whole = simulate(dyn, {line_start(), std::nullopt}, options);
  options.duration = 5.0;
  const simulation_result first = simulate(dyn, {line_start(), std::nullopt}, options);
  options.start_time = 5.0;
  const simulation_result second = simulate(dyn, {first.samples.back().z, std::nullopt}, options);
  EXPECT_DOUBLE_EQ(second.samples.front().t, 5.0);
  EXPECT_DOUBLE_EQ(second.samples.back().t, 10.0);
  EXPECT_EQ(second.samples.size(), 11u);
  EXPECT_MATRIX_NEAR(second.samples.back().z, whole.samples.back().z, 1e-9);
  EXPECT_NEAR(second.summary.final_error, whole.summary.final_error, 1e-9);
  options.start_time = std::numeric_limits<double>::infinity();
  EXPECT_EQ(formation::test::catch_precondition([&] {
              (void)simulate(dyn, {line_start(), std::nullopt}, options);
            }).field,
            "start_time");
}

}  // namespace
