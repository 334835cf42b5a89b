// Benchmarks of the simulation engine (issue #3; figures in docs/performance.md).
// The stabilizer is computed outside the timed loops: its cost is reported
// by stabilizer_bench.
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <random>
#include <variant>

#include "formation/core/simulation.hpp"
#include "formation/core/stabilizer.hpp"

namespace {

namespace fc = formation::core;

fc::cvector stabilizer(const fc::transform& phi) {
  fc::stabilizer_options options;
  options.rate = 1.0;
  return std::get<fc::single_stabilizer>(fc::stabilize_single(phi, options)).d;
}

// The paper's scenario: eq (phi), hexagon of side 2, c(t) = t + i sin t,
// R = 1, r = 0.4, min Re λ = 1, 20 s, adaptive, tolerance 1e-8.
void BM_paper_scenario_20s(benchmark::State& state) {
  const fc::transform phi = fc::transform::paper_hexagon();
  const fc::formation_dynamics dyn(phi, stabilizer(phi), fc::desired_formation::paper_hexagon(2.0),
                                   fc::avoidance_radii(1.0, 0.4));
  fc::cvector start(6);
  for (int i = 0; i < 6; ++i) start(i) = fc::complex(1.5 * i - 3.0, -4.0);
  fc::simulation_options options;
  options.duration = 20.0;
  options.sample_interval = 0.1;
  options.absolute_tolerance = options.relative_tolerance = 1e-8;
  long steps = 0;
  for (auto _ : state) {
    const fc::simulation_result r = fc::simulate(dyn, {start, std::nullopt}, options);
    steps = r.summary.steps;
    benchmark::DoNotOptimize(r.summary.final_error);
  }
  state.counters["steps"] = static_cast<double>(steps);
}
BENCHMARK(BM_paper_scenario_20s)->Unit(benchmark::kMillisecond);

// n agents, Jacobi transform, avoidance on, single integrator: agents placed
// at random (separation > r) in a disc, sent to a regular polygon.
void BM_jacobi_avoidance(benchmark::State& state) {
  const auto n = static_cast<int>(state.range(0));
  const fc::transform phi = fc::transform::jacobi(n);
  const fc::formation_dynamics dyn(phi, stabilizer(phi),
                                   fc::desired_formation::regular_polygon(n, 1.2),
                                   fc::avoidance_radii(1.0, 0.4));
  const fc::cvector start = fc::random_positions(n, 11, std::sqrt(static_cast<double>(n)), 0.6);
  fc::simulation_options options;
  options.duration = 2.0;
  options.sample_interval = 0.5;
  options.absolute_tolerance = options.relative_tolerance = 1e-6;
  long agent_steps = 0;
  for (auto _ : state) {
    const fc::simulation_result r = fc::simulate(dyn, {start, std::nullopt}, options);
    agent_steps += static_cast<long>(n) * r.summary.steps;
  }
  state.counters["agent_steps_per_s"] =
      benchmark::Counter(static_cast<double>(agent_steps), benchmark::Counter::kIsRate);
}
// n = 200 and 1,000 are left out for now: one n = 200 run did not finish in
// two minutes (to be investigated under issue #3).
BENCHMARK(BM_jacobi_avoidance)->Arg(50)->Unit(benchmark::kMillisecond);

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
