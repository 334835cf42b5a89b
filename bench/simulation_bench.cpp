// Benchmarks of the simulation engine (figures in docs/performance.md).
// The stabilizer is computed outside the timed loops: its cost is reported
// by stabilizer_bench.
#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <memory>
#include <numbers>
#include <random>
#include <utility>
#include <variant>

#include "formation/core/simulation.hpp"
#include "formation/core/stabilizer.hpp"

namespace {

namespace fc = formation::core;

fc::cvector stabilizer(const fc::transform& phi, bool polish = true) {
  fc::stabilizer_options options;
  options.rate = 1.0;
  options.polish = polish;
  return std::get<fc::single_stabilizer>(fc::stabilize_single(phi, options)).d;
}

// The paper's scenario: eq (phi), hexagon of side 2, c(t) = t + i sin t,
// R = 1, r = 0.4, min Re λ = 1, 20 s, adaptive, tolerance 1e-8; with the
// default (polished) D, and with the unpolished one the acceptance test
// uses (its error at t = 20 is below 1e-5, the polished one's is not).
void BM_paper_scenario_20s(benchmark::State& state) {
  const bool polish = state.range(0) != 0;
  const fc::transform phi = fc::transform::paper_hexagon();
  const fc::formation_dynamics dyn(phi, stabilizer(phi, polish),
                                   fc::desired_formation::paper_hexagon(2.0),
                                   fc::avoidance_radii(1.0, 0.4));
  fc::cvector start(6);
  for (int i = 0; i < 6; ++i) start(i) = fc::complex(1.5 * i - 3.0, -4.0);
  fc::simulation_options options;
  options.duration = 20.0;
  options.sample_interval = 0.1;
  options.absolute_tolerance = options.relative_tolerance = 1e-8;
  long steps = 0;
  double final_error = 0.0;
  for (auto _ : state) {
    const fc::simulation_result r = fc::simulate(dyn, {start, std::nullopt}, options);
    steps = r.summary.steps;
    final_error = r.summary.final_error;
    benchmark::DoNotOptimize(r.summary.final_error);
  }
  state.counters["steps"] = static_cast<double>(steps);
  state.counters["final_error"] = final_error;
}
BENCHMARK(BM_paper_scenario_20s)->ArgName("polish")->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

// n agents, Jacobi transform, avoidance on (R = 1, r = 0.4), single
// integrator: agents at random in a disc (separation 0.6), each sent to a
// random point of the same disc, so avoidance stays busy all the way.
// Measured: agents × accepted steps per wall second; the stabilizer is
// computed once per n, outside the timing (stabilizer_bench times it).
struct swarm_case {
  fc::formation_dynamics dynamics;
  fc::cvector start;
};

const swarm_case& jacobi_swarm(int n, bool natural_chain) {
  static std::map<std::pair<int, bool>, std::unique_ptr<swarm_case>> cache;
  auto& slot = cache[{n, natural_chain}];
  if (!slot) {
    const fc::transform phi =
        natural_chain ? fc::transform::jacobi(n)
                      : fc::transform::jacobi(n, {}, fc::transform::last_agent_first(n));
    const double radius = 0.8 * std::sqrt(static_cast<double>(n));
    const fc::cvector goal = fc::random_positions(n, 12, radius, 0.6);
    slot = std::make_unique<swarm_case>(
        swarm_case{fc::formation_dynamics(
                       phi, stabilizer(phi),
                       fc::desired_formation(goal, fc::time_function::constant(1.0), {}, {}, {}),
                       fc::avoidance_radii(1.0, 0.4)),
                   fc::random_positions(n, 11, radius, 0.6)});
  }
  return *slot;
}

void run_swarm(benchmark::State& state, bool natural_chain) {
  const auto n = static_cast<int>(state.range(0));
  const swarm_case& swarm = jacobi_swarm(n, natural_chain);
  fc::simulation_options options;
  options.duration = 1.0;
  options.sample_interval = 0.25;
  options.absolute_tolerance = options.relative_tolerance = 1e-6;
  long agent_steps = 0;
  long steps = 0;
  long events = 0;
  for (auto _ : state) {
    const fc::simulation_result r =
        fc::simulate(swarm.dynamics, {swarm.start, std::nullopt}, options);
    agent_steps += static_cast<long>(n) * r.summary.steps;
    steps = r.summary.steps;
    events = r.summary.avoidance_events;
  }
  state.counters["agent_steps_per_s"] =
      benchmark::Counter(static_cast<double>(agent_steps), benchmark::Counter::kIsRate);
  state.counters["steps"] = static_cast<double>(steps);
  state.counters["avoidance_events"] = static_cast<double>(events);
}

// The chain started with the last agent: its stabilizer is the O(n³)
// unit-step D, so n = 1,000 is within reach.
void BM_jacobi_avoidance(benchmark::State& state) { run_swarm(state, false); }
BENCHMARK(BM_jacobi_avoidance)
    ->Arg(50)
    ->Arg(100)
    ->Arg(200)
    ->Arg(400)
    ->Arg(1000)
    ->Unit(benchmark::kMillisecond);

// The paper's chain order: the greedy search's D, O(n⁴) to compute (n = 200
// takes minutes), and a stiffer closed loop; n = 50 only.
void BM_jacobi_natural_chain_avoidance(benchmark::State& state) { run_swarm(state, true); }
BENCHMARK(BM_jacobi_natural_chain_avoidance)->Arg(50)->Unit(benchmark::kMillisecond);

// The avoidance term alone for 10,000 agents at about five neighbours within
// R (uniform density 5/(πR²)), as the integrator evaluates it: grid buffers
// and output reused from one evaluation to the next.
fc::cvector swarm_at_five_neighbours(int n) {
  const double density = 5.0 / std::numbers::pi;  // agents per unit area, R = 1
  const double side = std::sqrt(n / density);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, side);
  fc::cvector z(n);
  for (int i = 0; i < n; ++i) z(i) = fc::complex(u(rng), u(rng));
  return z;
}

void BM_avoidance_10000(benchmark::State& state) {
  const fc::cvector z = swarm_at_five_neighbours(10000);
  const fc::avoidance_radii radii(1.0, 0.05);
  fc::neighbour_grid grid;
  long close_pairs = 0;
  grid.build(z, radii.detection());
  grid.for_each_close_pair([&](int, int, fc::complex, double) { ++close_pairs; });
  state.counters["neighbours_within_R"] = 2.0 * static_cast<double>(close_pairs) / 10000.0;
  fc::cvector input(z.size());
  for (auto _ : state) {
    input.setZero();
    fc::add_avoidance_input(z, radii, grid, input);
    benchmark::DoNotOptimize(input.data());
  }
}
BENCHMARK(BM_avoidance_10000)->Unit(benchmark::kMillisecond);

// The same through the one-shot call, which allocates its grid every time.
void BM_avoidance_10000_cold(benchmark::State& state) {
  const fc::cvector z = swarm_at_five_neighbours(10000);
  const fc::avoidance_radii radii(1.0, 0.05);
  for (auto _ : state) {
    const fc::cvector input = fc::avoidance_input(z, radii);
    benchmark::DoNotOptimize(input.data());
  }
}
BENCHMARK(BM_avoidance_10000_cold)->Unit(benchmark::kMillisecond);

}  // namespace
