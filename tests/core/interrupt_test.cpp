// Cooperative cancellation: every long computation of the core asks its
// interrupt between units of work and throws core::interrupted when told to
// stop, soon after, on inputs whose uninterrupted run would take long.
#include "formation/core/interrupt.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <string>

#include "formation/core/double_integrator.hpp"
#include "formation/core/error.hpp"
#include "formation/core/formation.hpp"
#include "formation/core/simulation.hpp"
#include "formation/core/stabilizer.hpp"
#include "formation/core/transform_analysis.hpp"

namespace {

using namespace formation::core;
using clock_type = std::chrono::steady_clock;

// Fires at its k-th question and after; counts every question.
struct countdown {
  explicit countdown(long fire_at) : state(std::make_shared<long>(0)), at(fire_at) {}
  [[nodiscard]] interrupt make() const {
    return interrupt([s = state, a = at] { return ++*s >= a; });
  }
  [[nodiscard]] long asked() const { return *state; }
  std::shared_ptr<long> state;
  long at;
};

double seconds_since(clock_type::time_point start) {
  return std::chrono::duration<double>(clock_type::now() - start).count();
}

// Runs f, expecting core::interrupted whose message names `where`; returns
// the seconds it took.
template <class F>
double expect_interrupted(F&& f, const std::string& where) {
  const auto start = clock_type::now();
  try {
    f();
    ADD_FAILURE() << "not interrupted";
  } catch (const interrupted& e) {
    EXPECT_NE(std::string(e.what()).find(where), std::string::npos) << e.what();
  }
  return seconds_since(start);
}

TEST(Interrupt, ADefaultInterruptNeverFires) {
  const interrupt none;
  EXPECT_FALSE(none.armed());
  EXPECT_FALSE(none.requested());
  EXPECT_NO_THROW(none.check("nothing"));
}

TEST(Interrupt, CheckEveryAsksOnlyAtTheStride) {
  const countdown c(1);
  const interrupt stop = c.make();
  for (long i = 1; i < 16; ++i) stop.check_every(i, 16, "a loop");
  EXPECT_EQ(c.asked(), 0);
  EXPECT_THROW(stop.check_every(16, 16, "a loop"), interrupted);
  EXPECT_EQ(c.asked(), 1);
}

TEST(Interrupt, IsNotAPreconditionError) {
  const interrupted e("x");
  EXPECT_EQ(dynamic_cast<const precondition_error*>(static_cast<const std::exception*>(&e)),
            nullptr);
}

// The paper's chain order at n = 150 needs the O(n⁴) greedy search (about a
// minute uninterrupted): the search stops at its 40th question.
TEST(Interrupt, StopsTheGreedyStabilizerSearch) {
  // The reversed chain: neither the unit-step nor the level D handles it.
  std::vector<int> reversed(150);
  for (int k = 0; k < 150; ++k) reversed[static_cast<std::size_t>(k)] = 149 - k;
  const transform t = transform::jacobi(150, {}, reversed);
  const countdown c(40);
  stabilizer_options options;
  options.stop = c.make();
  const double took =
      expect_interrupted([&] { (void)stabilize_single(t, options); }, "the stabilizer search");
  EXPECT_EQ(c.asked(), 40);
  EXPECT_LT(took, 5.0);
}

// The unit-step D of the last-agent-first chain at n = 600: seconds of
// eigen-solves uninterrupted; stopped inside its elimination.
TEST(Interrupt, StopsTheUnitStepStabilizer) {
  const transform t = transform::jacobi(600, {}, transform::last_agent_first(600));
  const countdown c(3);
  stabilizer_options options;
  options.stop = c.make();
  const double took =
      expect_interrupted([&] { (void)stabilize_single(t, options); }, "the unit-step stabilizer");
  EXPECT_LT(took, 2.0);
}

// Every question a whole stabilizer run asks (search, polish, final check,
// double integrator) can stop it: firing at the k-th throws for every k up
// to the number a complete run asks, and the run completes past it.
TEST(Interrupt, EveryCheckOfAStabilizerRunCanStopIt) {
  const transform t = transform::jacobi(8);
  double_options options;
  options.single.polish = true;
  const countdown never(1L << 40);
  options.single.stop = never.make();
  ASSERT_TRUE(std::holds_alternative<double_stabilizer>(stabilize_double(t, options)));
  const long total = never.asked();
  ASSERT_GT(total, 20);
  bool polish_seen = false;
  for (long k = 1; k <= total; ++k) {
    const countdown c(k);
    options.single.stop = c.make();
    try {
      (void)stabilize_double(t, options);
      ADD_FAILURE() << "question " << k << " of " << total << " did not stop the run";
    } catch (const interrupted& e) {
      polish_seen |= std::string(e.what()).find("the margin polish") != std::string::npos;
    }
  }
  EXPECT_TRUE(polish_seen);
  const countdown past(total + 1);
  options.single.stop = past.make();
  EXPECT_TRUE(std::holds_alternative<double_stabilizer>(stabilize_double(t, options)));
}

TEST(Interrupt, TheGreedySearchIsAnnouncedBeforeItStarts) {
  stabilizer_options options;
  int announced_n = 0;
  options.before_search = [&](int n, bool real, search_kind) {
    announced_n = n;
    EXPECT_TRUE(real);
    throw std::runtime_error("refused");
  };
  EXPECT_THROW((void)stabilize_single(transform::jacobi(10), options), std::runtime_error);
  EXPECT_EQ(announced_n, 10);
}

// Φ⁻¹ with a zero (0,0) entry: every leading minor takes an LU of its own
// block, O(n⁴) (seconds at n = 300); stopped inside that path.
TEST(Interrupt, StopsTheLeadingMinorsOnTheirSlowPath) {
  const int n = 300;
  cmatrix a = cmatrix::Identity(n, n);
  a(0, 0) = 0.0;
  a(0, 1) = 1.0;
  a(1, 0) = 1.0;
  const countdown c(30);
  const double took =
      expect_interrupted([&] { (void)analyze_inverse(a, c.make()); }, "a vanishing pivot");
  EXPECT_LT(took, 2.0);
}

TEST(Interrupt, NonzeroLeadingPivotsCountsUpToTheFirstVanishing) {
  cmatrix a = cmatrix::Identity(4, 4);
  EXPECT_EQ(nonzero_leading_pivots(a), 4);
  // The leading 2×2 block [[1, 2], [2, 4]] is singular: the second pivot vanishes.
  a(0, 1) = 2.0;
  a(1, 0) = 2.0;
  a(1, 1) = 4.0;
  EXPECT_EQ(nonzero_leading_pivots(a), 1);
  a(0, 0) = 0.0;
  EXPECT_EQ(nonzero_leading_pivots(a), 0);
}

struct swarm {
  formation_dynamics dynamics;
  initial_condition initial;
};

// The paper's hexagon, with avoidance or without (then there is no check
// of the desired formation before the run).
swarm hexagon(bool avoidance = true) {
  const transform t = transform::paper_hexagon();
  const auto found = stabilize_single(t);
  const cvector d = std::get<single_stabilizer>(found).d;
  cvector z(6);
  for (int i = 0; i < 6; ++i) z(i) = complex(1.5 * i - 3.75, -4.0);
  std::optional<avoidance_radii> radii;
  if (avoidance) radii.emplace(1.0, 0.4);
  return {formation_dynamics(t, d, desired_formation::paper_hexagon(2.0), radii),
          {z, std::nullopt}};
}

// The check of the desired formation before a run samples it four times per
// sample interval: 8 million times here, seconds uninterrupted.
TEST(Interrupt, StopsTheChecksBeforeASimulation) {
  const swarm s = hexagon();
  simulation_options options;
  options.duration = 2e6;
  options.max_duration = 1e7;
  options.sample_interval = 1.0;
  options.max_samples = 3'000'000;
  const countdown c(100);
  options.stop = c.make();
  const double took = expect_interrupted([&] { (void)simulate(s.dynamics, s.initial, options); },
                                         "the check of the desired formation");
  EXPECT_LT(took, 1.0);
}

TEST(Interrupt, StopsTheIntegration) {
  const swarm s = hexagon(false);
  simulation_options options;
  options.duration = 1e5;  // 10⁸ fixed steps: minutes of integration uninterrupted
  options.sample_interval = 10.0;
  options.method = integration_method::rk4;
  const countdown c(2000);
  options.stop = c.make();
  const double took = expect_interrupted([&] { (void)simulate(s.dynamics, s.initial, options); },
                                         "the integration");
  EXPECT_LT(took, 2.0);
}

TEST(Interrupt, StopsTheRandomPlacement) {
  const countdown c(3);
  const double took =
      expect_interrupted([&] { (void)random_positions(2000, 1, 60.0, 1.0, 0.0, c.make()); },
                         "the random initial positions");
  EXPECT_LT(took, 1.0);
}

}  // namespace
