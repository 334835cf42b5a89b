// Benchmarks of the diagonal stabilizer search (docs/mathematics.md §3). Every timed
// iteration runs the search and the independent verification of its result;
// the margin ρ = min Re λ / max |λ| of the last result is reported as the
// counter "rho". A benchmark whose search fails, or whose result does not
// verify as stable, is reported as an error rather than timed.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <optional>
#include <random>
#include <string>
#include <variant>

#include "formation/core/double_integrator.hpp"
#include "formation/core/linalg.hpp"
#include "formation/core/objectives.hpp"
#include "formation/core/pairing.hpp"
#include "formation/core/quality.hpp"
#include "formation/core/stabilizer.hpp"
#include "formation/core/transform.hpp"
#include "formation/core/verification.hpp"

namespace {

namespace fc = formation::core;

// Φ with independent standard Gaussian entries (real, or real and imaginary
// parts), from a fixed seed.
fc::transform random_gaussian_transform(int n, std::uint32_t seed, bool complex_entries = false) {
  std::mt19937 engine(seed);
  std::normal_distribution<double> gaussian(0.0, 1.0);
  fc::cmatrix phi(n, n);
  for (Eigen::Index i = 0; i < phi.rows(); ++i) {
    for (Eigen::Index j = 0; j < phi.cols(); ++j) {
      const double re = gaussian(engine);
      phi(i, j) = fc::complex(re, complex_entries ? gaussian(engine) : 0.0);
    }
  }
  return fc::transform::from_matrix(phi);
}

// Times stabilize_single + verify_single on a transform built outside the
// loop, with the core's default options (the given pairing, polished) unless
// others are given.
void run_single(benchmark::State& state, const fc::transform& t,
                const fc::stabilizer_options& options = {}) {
  const fc::cmatrix& inverse = t.inverse();  // computed once, outside the timed loop
  double rho = 0.0;
  for (auto _ : state) {
    const auto result = fc::stabilize_single(t, options);
    const auto* found = std::get_if<fc::single_stabilizer>(&result);
    if (found == nullptr) {
      state.SkipWithError(
          ("no stabilizer found: " + std::get<fc::no_stabilizer>(result).reason).c_str());
      break;
    }
    const auto verified = fc::verify_single(inverse, found->d);
    benchmark::DoNotOptimize(verified.min_real_part);
    if (!verified.stable) {
      state.SkipWithError("the stabilizer found does not verify as stable");
      break;
    }
    rho = verified.eigenvalue_ratio;
  }
  state.counters["n"] = static_cast<double>(t.size());
  state.counters["rho"] = rho;
}

// Runs `body` and turns an exception (a broken precondition) into an error.
template <class Body>
void guarded(benchmark::State& state, Body body) {
  try {
    body();
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
  }
}

// (a) The paper's running example: the Jacobi transform of 6 unit masses.
void BM_single_jacobi_6(benchmark::State& state) {
  guarded(state, [&] { run_single(state, fc::transform::jacobi(6)); });
}
BENCHMARK(BM_single_jacobi_6)->Unit(benchmark::kMillisecond);

// (b) A dense random real Φ, n = 40, fixed seed.
void BM_single_random_gaussian_40(benchmark::State& state) {
  guarded(state, [&] { run_single(state, random_gaussian_transform(40, 20240601U)); });
}
BENCHMARK(BM_single_random_gaussian_40)->Unit(benchmark::kMillisecond);

// (b') A dense random complex Φ, n = 40: complex D, complex eigen-solvers.
void BM_single_random_complex_gaussian_40(benchmark::State& state) {
  guarded(state, [&] { run_single(state, random_gaussian_transform(40, 20240601U, true)); });
}
BENCHMARK(BM_single_random_complex_gaussian_40)->Unit(benchmark::kMillisecond);

// (b'') The same, unpolished: what POST /stabilizers computes for it with
// "pairing": "given" (the polish is opt-in there, docs/stabilizers.md §5).
void BM_single_random_complex_gaussian_40_unpolished(benchmark::State& state) {
  fc::stabilizer_options options;
  options.polish = false;
  guarded(state,
          [&] { run_single(state, random_gaussian_transform(40, 20240601U, true), options); });
}
BENCHMARK(BM_single_random_complex_gaussian_40_unpolished)->Unit(benchmark::kMillisecond);

// (c) A large Jacobi transform: the natural order fails here in floating
// point, the greedy ordering does not.
void BM_single_jacobi_100(benchmark::State& state) {
  guarded(state, [&] { run_single(state, fc::transform::jacobi(100)); });
}
BENCHMARK(BM_single_jacobi_100)->Unit(benchmark::kMillisecond);

// (d) Jacobi n = 10, 20, 40, 80: the growth of the cost with n.
void BM_single_jacobi_family(benchmark::State& state) {
  const auto n = static_cast<int>(state.range(0));
  guarded(state, [&] { run_single(state, fc::transform::jacobi(n)); });
  state.SetComplexityN(state.range(0));
}
BENCHMARK(BM_single_jacobi_family)
    ->Arg(10)
    ->Arg(20)
    ->Arg(40)
    ->Arg(80)
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oAuto);

// (d') The Jacobi chain started with the last agent, n = 100 … 1,000: the
// unit-step D (O(n³): a few eigen-solves and the verification). The D of
// the simulation benchmark's swarms.
void BM_single_jacobi_last_agent_first(benchmark::State& state) {
  const auto n = static_cast<int>(state.range(0));
  const fc::transform t = fc::transform::jacobi(n, {}, fc::transform::last_agent_first(n));
  guarded(state, [&] { run_single(state, t); });
  state.SetComplexityN(state.range(0));
}
BENCHMARK(BM_single_jacobi_last_agent_first)
    ->Arg(100)
    ->Arg(200)
    ->Arg(400)
    ->Arg(1000)
    ->Unit(benchmark::kMillisecond)
    ->Complexity(benchmark::oAuto);

// (d'') The Jacobi transform in its natural chain order (the paper's), n =
// 100 and 200: the level D, after the unit-step D fails (core defaults:
// the given pairing).
void BM_single_jacobi_natural(benchmark::State& state) {
  const auto n = static_cast<int>(state.range(0));
  guarded(state, [&] { run_single(state, fc::transform::jacobi(n)); });
}
BENCHMARK(BM_single_jacobi_natural)->Arg(100)->Arg(200)->Unit(benchmark::kMillisecond);

// (d''') The same with the level D alone: the greedy search that runs after
// it up to level_search_up_to is vetoed.
void BM_single_jacobi_levels(benchmark::State& state) {
  const auto n = static_cast<int>(state.range(0));
  fc::stabilizer_options options;
  options.search_after_levels = [](int, bool, fc::search_kind) { return false; };
  guarded(state, [&] { run_single(state, fc::transform::jacobi(n), options); });
}
BENCHMARK(BM_single_jacobi_levels)->Arg(100)->Arg(200)->Unit(benchmark::kMillisecond);

// Registers `function` at n = 200, one iteration, only when the environment
// variable FORMATION_BENCH_LARGE is set.
bool register_large(const char* name, void (*function)(benchmark::State&)) {
  const char* large = std::getenv("FORMATION_BENCH_LARGE");
  if (large != nullptr && *large != '\0') {
    benchmark::RegisterBenchmark(name, function)
        ->Arg(200)
        ->Iterations(1)
        ->Unit(benchmark::kMillisecond);
  }
  return true;
}

// The server's default stabilizer options (docs/stabilizers.md §5): the
// matched pairing, unpolished, rate 1.
fc::stabilizer_options server_default() {
  fc::stabilizer_options options;
  options.pairing = fc::pairing_choice::matched;
  options.polish = false;
  options.rate = 1.0;
  return options;
}

// (d‴) The server's default for Jacobi n = 100 (and 200 with
// FORMATION_BENCH_LARGE): the matched pairing, unpolished, rate 1, with its
// verification (docs/stabilizers.md §5). Counter: ρ of the result.
void BM_single_jacobi_matched(benchmark::State& state) {
  const auto n = static_cast<int>(state.range(0));
  guarded(state, [&] {
    const fc::transform t = fc::transform::jacobi(n);
    double rho = 0.0;
    for (auto _ : state) {
      const auto result = fc::stabilize_single(t, server_default());
      const auto* found = std::get_if<fc::single_stabilizer>(&result);
      if (found == nullptr) {
        state.SkipWithError("no stabilizer found");
        break;
      }
      rho = found->verified.eigenvalue_ratio;
    }
    state.counters["rho"] = rho;
  });
}
BENCHMARK(BM_single_jacobi_matched)->Arg(100)->Iterations(1)->Unit(benchmark::kMillisecond);
const bool large_matched_registered =
    register_large("BM_single_jacobi_matched", BM_single_jacobi_matched);

// (e) The paper's 6-agent transform, eq (phi): its Φ⁻¹ has vanishing leading
// minors 2–4, so only a non-natural ordering works.
void BM_single_paper_hexagon(benchmark::State& state) {
  guarded(state, [&] { run_single(state, fc::transform::paper_hexagon()); });
}
BENCHMARK(BM_single_paper_hexagon)->Unit(benchmark::kMillisecond);

// The double integrator on the Jacobi transform n = 6: D₁ search, γ, and the
// verification of the 2n×2n closed loop.
void BM_double_jacobi_6(benchmark::State& state) {
  guarded(state, [&] {
    const auto t = fc::transform::jacobi(6);
    double decay = 0.0;
    for (auto _ : state) {
      const auto result = fc::stabilize_double(t);
      const auto* found = std::get_if<fc::double_stabilizer>(&result);
      if (found == nullptr || !found->verified.stable) {
        state.SkipWithError("no verified double-integrator stabilizer found");
        break;
      }
      // DoNotOptimize on a const value: 1.7.1's non-const overload can
      // clobber a double held in a register with GCC.
      const double rate = found->verified.decay_rate;
      benchmark::DoNotOptimize(rate);
      decay = rate;
    }
    state.counters["decay_rate"] = decay;
  });
}
BENCHMARK(BM_double_jacobi_6)->Unit(benchmark::kMillisecond);

// The stabilizer a benchmark starts from, found outside its timed loop;
// nullopt, with the benchmark marked skipped, when there is none.
std::optional<fc::single_stabilizer> starting_stabilizer(benchmark::State& state,
                                                         const fc::transform& t,
                                                         const fc::stabilizer_options& options) {
  auto result = fc::stabilize_single(t, options);
  auto* found = std::get_if<fc::single_stabilizer>(&result);
  if (found == nullptr) {
    state.SkipWithError("no stabilizer found");
    return std::nullopt;
  }
  return std::move(*found);
}

// The quality report (quality.hpp) of the stabilizer of `t`; the
// stabilizer is found outside the timed loop. Counters: the guaranteed
// transient peak and the stability radius.
void run_quality(benchmark::State& state, const fc::transform& t,
                 const fc::stabilizer_options& options = {}) {
  const auto found = starting_stabilizer(state, t, options);
  if (!found) return;
  fc::quality_report report;
  for (auto _ : state) {
    report = fc::assess_single(t.inverse(), found->d);
    const double peak = report.peak.upper;
    benchmark::DoNotOptimize(peak);
  }
  state.counters["n"] = static_cast<double>(t.size());
  state.counters["peak"] = report.peak.upper;
  state.counters["radius"] = report.stability_radius;
  state.counters["decay"] = report.decay_rate;
}

// The Jacobi transform in the last-agent-first order.
void run_quality_jacobi(benchmark::State& state, int n) {
  run_quality(state, fc::transform::jacobi(n, {}, fc::transform::last_agent_first(n)));
}

void BM_quality_report_jacobi_20(benchmark::State& state) {
  guarded(state, [&] { run_quality_jacobi(state, 20); });
}
BENCHMARK(BM_quality_report_jacobi_20)->Unit(benchmark::kMillisecond);

void BM_quality_report_jacobi_100(benchmark::State& state) {
  guarded(state, [&] { run_quality_jacobi(state, 100); });
}
BENCHMARK(BM_quality_report_jacobi_100)->Unit(benchmark::kMillisecond);

// The paper's chain order at n = 100 with the given pairing: the greedy
// search's D (the default there), then the level D alone. Both are far
// from normal (transient peaks near 190 and 130), which makes the
// guaranteed peak's march long.
void BM_quality_report_jacobi_natural_100(benchmark::State& state) {
  guarded(state, [&] { run_quality(state, fc::transform::jacobi(100)); });
}
BENCHMARK(BM_quality_report_jacobi_natural_100)->Unit(benchmark::kMillisecond);

void BM_quality_report_jacobi_levels_100(benchmark::State& state) {
  fc::stabilizer_options options;
  options.search_after_levels = [](int, bool, fc::search_kind) { return false; };
  guarded(state, [&] { run_quality(state, fc::transform::jacobi(100), options); });
}
BENCHMARK(BM_quality_report_jacobi_levels_100)->Unit(benchmark::kMillisecond);

// GET …/transient's curve: 201 points of ‖e^{−Kt}‖₂ for Jacobi n = 20 and
// 100 with the default stabilizer, over 20 time constants; the cost model
// of the route (compute_budget.cpp) is calibrated on it.
void BM_transient_curve_jacobi(benchmark::State& state) {
  const auto n = static_cast<int>(state.range(0));
  guarded(state, [&] {
    const fc::transform t = fc::transform::jacobi(n);
    const auto result = fc::stabilize_single(t, server_default());
    const auto* found = std::get_if<fc::single_stabilizer>(&result);
    if (found == nullptr) {
      state.SkipWithError("no stabilizer found");
      return;
    }
    const fc::cmatrix k = fc::paired_gain(t.inverse(), found->d, found->pairing);
    double peak = 0.0;
    for (auto _ : state) {
      const fc::transient_curve c = fc::single_transient_curve(k, 20.0, 201);
      const double largest = *std::max_element(c.norms.begin(), c.norms.end());
      benchmark::DoNotOptimize(largest);  // const: see BM_double_jacobi_6
      peak = largest;
    }
    state.counters["n"] = n;
    state.counters["grid_peak"] = peak;
  });
}
BENCHMARK(BM_transient_curve_jacobi)->Arg(20)->Arg(100)->Unit(benchmark::kMillisecond);

// The "lq" objective (objectives.hpp) on Jacobi n = 12, 20, 40 from the
// default stabilizer: the descent alone is timed. Counters: J at the best
// scaling of the start, J after the descent, and their ratio.
// The lq objective from the margin construction (given pairing, no rate):
// J at the best scaling of the construction, the result, their ratio (bar
// ≥ 1.5 on Jacobi n = 12, 20 and the paper's Φ), and the descent from the
// chain start (J_chain; chain_chosen = 1 when it gave the result).
void run_lq(benchmark::State& state, const fc::transform& t) {
  const auto found = starting_stabilizer(state, t, {});
  if (!found) return;
  fc::optimised_gain g;
  for (auto _ : state) {
    g = fc::minimise_lq(t.inverse(), found->d);
    const double objective = g.objective;  // const: see BM_double_jacobi_6
    benchmark::DoNotOptimize(objective);
  }
  state.counters["n"] = static_cast<double>(t.size());
  state.counters["J_scaled_start"] = g.objective_scaled;
  state.counters["J"] = g.objective;
  state.counters["ratio"] = g.objective_scaled / g.objective;
  state.counters["J_chain"] = g.chain ? g.chain->objective : std::nan("");
  state.counters["chain_chosen"] = g.chain && g.chain->chosen ? 1.0 : 0.0;
}

void BM_lq_objective_jacobi(benchmark::State& state) {
  const auto n = static_cast<int>(state.range(0));
  guarded(state, [&] { run_lq(state, fc::transform::jacobi(n)); });
}
BENCHMARK(BM_lq_objective_jacobi)->Arg(12)->Arg(20)->Arg(40)->Unit(benchmark::kMillisecond);

// The "transient" objective (the sampled peak's descent) on Jacobi n = 20,
// 40 and 60 with the matched pairing (the API's default), from its margin
// construction: the descent alone is timed. Counters: e^Φ before and after.
void BM_transient_objective_jacobi(benchmark::State& state) {
  const auto n = static_cast<int>(state.range(0));
  guarded(state, [&] {
    const fc::transform t = fc::transform::jacobi(n);
    fc::stabilizer_options options;
    options.pairing = fc::pairing_choice::matched;
    options.polish = false;
    const auto found = starting_stabilizer(state, t, options);
    if (!found) return;
    fc::optimised_gain g;
    for (auto _ : state) {
      g = fc::minimise_transient(t.inverse(), found->d, found->pairing);
      const double objective = g.objective;  // const: see BM_double_jacobi_6
      benchmark::DoNotOptimize(objective);
    }
    state.counters["n"] = static_cast<double>(n);
    state.counters["peak_start"] = std::exp(g.objective_start);
    state.counters["peak"] = std::exp(g.objective);
    state.counters["iterations"] = g.iterations;
  });
}
BENCHMARK(BM_transient_objective_jacobi)->Arg(20)->Arg(40)->Arg(60)->Unit(benchmark::kMillisecond);

void BM_lq_objective_paper_hexagon(benchmark::State& state) {
  guarded(state, [&] { run_lq(state, fc::transform::paper_hexagon()); });
}
BENCHMARK(BM_lq_objective_paper_hexagon)->Unit(benchmark::kMillisecond);

}  // namespace
