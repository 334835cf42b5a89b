// The measurements behind the default pairing and objective of a stabilizer
// (docs/stabilizers.md, "Defaults"): every candidate design runs the same
// simulations, with collision avoidance, and the table gives what a user of
// the run sees: the worst distance of an agent from its goal over the run
// (how far agents swing out of the formation), the final error, the
// integrator's steps (accepted + rejected: how stiff the loop is), the
// minimum distance between agents, collisions, and the time the design and
// the run took. Scenarios: the README's (the paper's Φ and hexagon, agents
// on a line) and Jacobi n = 6, 12, 20 from seeded random starts (several
// seeds each, the worst and the median reported). Built into tools/.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <variant>
#include <vector>

#include "formation/core/dynamics.hpp"
#include "formation/core/formation.hpp"
#include "formation/core/simulation.hpp"
#include "formation/core/stabilizer_design.hpp"
#include "formation/core/transform.hpp"

namespace fc = formation::core;

namespace {

struct scenario {
  std::string name;
  fc::transform t;
  fc::desired_formation formation;
  std::vector<fc::cvector> starts;  // one run per start
  double duration = 20.0;
};

struct candidate {
  const char* pairing_name;
  fc::pairing_choice pairing;
  fc::design_objective objective;
  bool polish;
};

struct run_figures {
  double excursion = 0.0;  // max over samples and agents of |z_i − z_d,i|
  double start_excursion = 0.0;
  double final_error = 0.0;
  long steps = 0;
  double min_distance = 0.0;
  long collisions = 0;
  double seconds = 0.0;
  bool completed = false;
};

std::vector<fc::cvector> random_starts(int n, double radius, int count) {
  std::vector<fc::cvector> starts;
  for (int seed = 1; seed <= count; ++seed) {
    starts.push_back(fc::random_positions(n, static_cast<std::uint64_t>(seed), radius, 0.8));
  }
  return starts;
}

std::vector<scenario> scenarios() {
  std::vector<scenario> list;
  fc::cvector line(6);
  for (int i = 0; i < 6; ++i) line[i] = fc::complex(-3.0 + 1.5 * i, -4.0);
  list.push_back({"README (paper's Φ)",
                  fc::transform::paper_hexagon(),
                  fc::desired_formation::paper_hexagon(2.0),
                  {line},
                  20.0});
  for (int n : {6, 12, 20}) {
    list.push_back({"Jacobi " + std::to_string(n), fc::transform::jacobi(n),
                    fc::desired_formation::regular_polygon(n, 2.0), random_starts(n, 2.0 * n, 5),
                    20.0});
  }
  return list;
}

double worst_excursion(const fc::simulation_sample& s, const fc::desired_formation& f) {
  const fc::cvector goal = f.desired(s.t).position;
  return (s.z - goal).cwiseAbs().maxCoeff();
}

run_figures run(const scenario& sc, const fc::single_stabilizer& gain, const fc::cvector& start) {
  const fc::avoidance_radii radii(1.0, 0.4);
  const fc::formation_dynamics dynamics(sc.t, gain.d, sc.formation, radii, std::nullopt,
                                        gain.pairing);
  fc::simulation_options options;
  options.duration = sc.duration;
  options.sample_interval = 0.05;
  run_figures f;
  const auto begin = std::chrono::steady_clock::now();
  const fc::simulation_result r = fc::simulate(dynamics, {start, std::nullopt}, options);
  f.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  for (const auto& s : r.samples)
    f.excursion = std::max(f.excursion, worst_excursion(s, sc.formation));
  f.start_excursion = worst_excursion(r.samples.front(), sc.formation);
  f.final_error = r.summary.final_error;
  f.steps = r.summary.steps + r.summary.rejected_steps;
  f.min_distance = r.summary.min_distance;
  f.collisions = r.summary.collisions;
  f.completed = r.summary.stop == fc::stop_reason::completed;
  return f;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

void row(const scenario& sc, const candidate& c) {
  fc::design_options options;
  options.construction.pairing = c.pairing;
  options.construction.rate = 1.0;
  options.construction.polish = c.polish;
  options.objective = c.objective;
  const auto begin = std::chrono::steady_clock::now();
  const auto result = fc::design_single(sc.t, options);
  const double design_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  const std::string objective =
      std::string(fc::to_string(c.objective)) + (c.objective == fc::design_objective::margin
                                                     ? (c.polish ? " (polished)" : " (unpolished)")
                                                     : "");
  std::printf("| %s | %s | %s | ", sc.name.c_str(), c.pairing_name, objective.c_str());
  if (const auto* none = std::get_if<fc::no_stabilizer>(&result)) {
    std::printf("not found: %s |\n", none->reason.c_str());
    return;
  }
  const auto& gain = std::get<fc::designed_single>(result).stabilizer;
  std::vector<double> excursion, ratio, steps, final_error, min_distance, seconds;
  long collisions = 0;
  int incomplete = 0;
  for (const fc::cvector& start : sc.starts) {
    const run_figures f = run(sc, gain, start);
    excursion.push_back(f.excursion);
    ratio.push_back(f.excursion / f.start_excursion);
    steps.push_back(static_cast<double>(f.steps));
    final_error.push_back(f.final_error);
    min_distance.push_back(f.min_distance);
    seconds.push_back(f.seconds);
    collisions += f.collisions;
    if (!f.completed) ++incomplete;
  }
  std::printf("%.3g | %.2f / %.2f | %.0f / %.0f | %.1e | %.3f | %ld%s | %.3f | %.4f |\n",
              *std::max_element(excursion.begin(), excursion.end()), median(ratio),
              *std::max_element(ratio.begin(), ratio.end()), median(steps),
              *std::max_element(steps.begin(), steps.end()),
              *std::max_element(final_error.begin(), final_error.end()),
              *std::min_element(min_distance.begin(), min_distance.end()), collisions,
              incomplete > 0 ? (" (" + std::to_string(incomplete) + " incomplete)").c_str() : "",
              design_seconds, median(seconds));
}

}  // namespace

int main() {
  const std::vector<candidate> candidates = {
      {"given", fc::pairing_choice::given, fc::design_objective::margin, true},
      {"given", fc::pairing_choice::given, fc::design_objective::margin, false},
      {"given", fc::pairing_choice::given, fc::design_objective::lq, false},
      {"matched", fc::pairing_choice::matched, fc::design_objective::margin, true},
      {"matched", fc::pairing_choice::matched, fc::design_objective::margin, false},
      {"matched", fc::pairing_choice::matched, fc::design_objective::lq, false},
      {"matched", fc::pairing_choice::matched, fc::design_objective::transient, false},
  };
  std::printf(
      "| scenario | pairing | objective | worst excursion | excursion / start (median / worst) | "
      "steps (median / worst) | final error (worst) | min distance | collisions | "
      "design s | run s (median) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const scenario& sc : scenarios()) {
    for (const candidate& c : candidates) {
      if (c.objective == fc::design_objective::transient && sc.t.size() > 12) continue;
      row(sc, c);
    }
  }
}
