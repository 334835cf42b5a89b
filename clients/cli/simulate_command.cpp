#include "simulate_command.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include "formation/core/error.hpp"
#include "formation/core/simulation.hpp"

namespace formation::cli {
namespace {

namespace fc = formation::core;

fc::desired_formation make_formation(const simulate_request& r, int n) {
  if (r.formation == "paper") {
    if (n != 6) throw fc::precondition_error("formation", "the paper's hexagon needs n = 6");
    return fc::desired_formation::paper_hexagon(r.side);
  }
  return fc::desired_formation::regular_polygon(n, r.side);
}

// Start positions: a line below the formation (the paper-scenario tests'
// start), seeded random positions in a disc, or every agent at the antipode
// of its goal (the swap through the centre).
fc::cvector make_start(const simulate_request& r, const fc::desired_formation& goal, int n) {
  fc::cvector z(n);
  if (r.start == "line") {
    for (int i = 0; i < n; ++i) z(i) = fc::complex(1.5 * i - 1.5 * (n - 1) / 2.0, -4.0);
    return z;
  }
  const fc::cvector target = goal.desired(0.0).position;
  if (r.start == "antipodes") {
    const fc::complex centre = target.mean();
    return (2.0 * centre - target.array()).matrix();
  }
  const double separation = r.avoidance ? 1.5 * r.avoidance->second : 0.5;
  const double radius = std::max(3.0, separation * std::sqrt(static_cast<double>(n)) * 1.5);
  return fc::random_positions(n, r.seed, radius, separation, target.mean());
}

void print_summary(std::ostream& out, const fc::simulation_summary& s, std::size_t samples,
                   double settling_tolerance) {
  out << "  samples: " << samples << '\n';
  out << "  steps: " << s.steps << " accepted, " << s.rejected_steps << " rejected ("
      << s.barrier_rejections << " at the avoidance barrier)\n";
  out << "  final error ‖z − z_d‖: " << s.final_error << '\n';
  out << "  tail error (max over the last 10 %): " << s.tail_error << '\n';
  out << "  settling time (error ≤ " << settling_tolerance << "): ";
  if (s.settling_time) {
    out << *s.settling_time << '\n';
  } else {
    out << "not settled\n";
  }
  out << "  min distance: " << s.min_distance << " at t = " << s.min_distance_time << '\n';
  out << "  collisions: " << s.collisions << '\n';
  out << "  avoidance events: " << s.avoidance_events << '\n';
  out << "  stopped: " << fc::to_string(s.stop) << '\n';
  out << "  agents off their goal: " << s.off_goal.size() << '\n';
  for (const fc::agent_shortfall& a : s.off_goal) {
    out << "    agent " << a.agent << " (" << a.distance << " away): " << a.reason << '\n';
  }
  for (const std::string& w : s.warnings) out << "  warning: " << w << '\n';
}

}  // namespace

int run_simulation(std::ostream& out, const fc::transform& phi, const fc::cvector& d,
                   const std::optional<fc::cvector>& d2, const std::vector<int>& pairing,
                   const simulate_request& request) {
  if (request.domain != "z" && request.domain != "xi") {
    throw fc::precondition_error("domain", "domain must be z or xi");
  }
  const int n = phi.size();
  std::optional<fc::avoidance_radii> radii;
  if (request.avoidance) {
    try {
      radii.emplace(request.avoidance->first, request.avoidance->second);
    } catch (const fc::precondition_error& e) {  // both radii come from --avoidance R,r
      throw fc::precondition_error("avoidance", e.what());
    }
  }
  const fc::desired_formation goal = make_formation(request, n);
  const fc::formation_dynamics dynamics(phi, d, goal, radii, d2, pairing);
  fc::simulation_options options;
  options.duration = request.duration;
  options.sample_interval = request.sample_interval;
  options.absolute_tolerance = options.relative_tolerance = request.tolerance;
  options.domain = request.domain == "xi" ? fc::simulation_domain::xi : fc::simulation_domain::z;
  const fc::initial_condition start{make_start(request, goal, n), std::nullopt};

  const auto begin = std::chrono::steady_clock::now();
  const fc::simulation_result result = fc::simulate(dynamics, start, options);
  const auto end = std::chrono::steady_clock::now();

  out << "\nsimulation (" << (d2 ? "double" : "single") << " integrator, domain " << request.domain
      << ", ";
  if (radii) {
    out << "avoidance R = " << radii->detection() << ", r = " << radii->avoidance();
  } else {
    out << "no avoidance";
  }
  out << ", " << request.duration << " s, tolerance " << request.tolerance << ")\n";
  print_summary(out, result.summary, result.samples.size(), options.settling_tolerance);
  out << "  wall time: " << std::chrono::duration<double, std::milli>(end - begin).count()
      << " ms\n";
  const bool clean =
      result.summary.stop == fc::stop_reason::completed && result.summary.collisions == 0;
  return clean ? 0 : 1;
}

}  // namespace formation::cli
