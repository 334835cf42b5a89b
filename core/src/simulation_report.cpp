#include "simulation_report.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace formation::core::detail {
namespace {

// Why agent i is not at its goal at the end of the run, in words a user can
// act on: the run ended early, a neighbour holds it off, two goals are
// closer than r, or it was still on its way.
std::string shortfall_reason(const formation_dynamics& dynamics, const simulation_summary& summary,
                             long late_events, const cvector& z, const cvector& goal,
                             Eigen::Index i) {
  std::ostringstream why;
  switch (summary.stop) {
    case stop_reason::callback:
      return "the run was stopped early, before it settled";
    case stop_reason::diverged:
      return "the run diverged";
    case stop_reason::step_limit:
      return "the step limit ended the run before it settled";
    case stop_reason::completed:
      break;
  }
  const std::optional<avoidance_radii>& radii = dynamics.radii();
  if (radii) {
    Eigen::Index nearest = -1;
    double nearest_distance = std::numeric_limits<double>::infinity();
    Eigen::Index goal_clash = -1;
    for (Eigen::Index j = 0; j < z.size(); ++j) {
      if (j == i) continue;
      const double d = std::abs(z(i) - z(j));
      if (d < nearest_distance) {
        nearest_distance = d;
        nearest = j;
      }
      if (std::abs(goal(i) - goal(j)) <= radii->avoidance()) goal_clash = j;
    }
    if (goal_clash >= 0) {
      why << "its goal is within the avoidance radius r of agent " << goal_clash
          << "'s goal: tracking and avoidance conflict";
      return why.str();
    }
    if (nearest_distance < radii->detection()) {
      why << "held off by collision avoidance: agent " << nearest << " is at distance "
          << nearest_distance << " < R = " << radii->detection();
      return why.str();
    }
  }
  if (late_events > 0) {
    // The gain K_z = Φ⁻¹D is dense: every agent's velocity depends on every
    // error, so manoeuvres anywhere in the swarm keep everybody moving.
    why << "the swarm had not settled: " << late_events
        << " avoidance encounters in the last 10 % of the run, and K_z = Φ⁻¹D passes each "
           "manoeuvre on to every agent (a faster D, rate, makes tracking dominate avoidance)";
    return why.str();
  }
  why << "still on its way when the run ended (" << std::abs(z(i) - goal(i))
      << " from its goal): a longer run or a faster D";
  return why.str();
}

}  // namespace

void finish_summary(const formation_dynamics& dynamics, const simulation_options& options,
                    long late_events, simulation_result& result) {
  simulation_summary& summary = result.summary;
  const simulation_sample& last = result.samples.back();
  summary.final_error = last.error;
  const double start = result.samples.front().t;
  const double tail_start = start + 0.9 * (last.t - start);
  for (const auto& s : result.samples) {
    if (s.t >= tail_start) summary.tail_error = std::max(summary.tail_error, s.error);
  }
  for (auto it = result.samples.rbegin(); it != result.samples.rend(); ++it) {
    if (it->error > options.settling_tolerance) break;
    summary.settling_time = it->t;
  }
  const cvector goal = dynamics.desired().desired(last.t).position;
  for (Eigen::Index i = 0; i < last.z.size(); ++i) {
    const double distance = std::abs(last.z(i) - goal(i));
    if (!(distance <= options.settling_tolerance)) {
      summary.off_goal.push_back(
          {static_cast<int>(i), distance,
           shortfall_reason(dynamics, summary, late_events, last.z, goal, i)});
    }
  }
  if (summary.collisions > 0) {
    summary.warnings.push_back(std::to_string(summary.collisions) +
                               " collisions: a pair came to or inside the collision radius");
  }
  if (!summary.off_goal.empty() && summary.stop == stop_reason::completed) {
    summary.warnings.push_back(std::to_string(summary.off_goal.size()) +
                               " agents ended off their goal (see off_goal)");
  }
}

}  // namespace formation::core::detail

namespace formation::core {

std::string_view to_string(stop_reason reason) noexcept {
  switch (reason) {
    case stop_reason::completed:
      return "completed";
    case stop_reason::callback:
      return "cancelled";
    case stop_reason::diverged:
      return "diverged";
    case stop_reason::step_limit:
      return "step_limit";
  }
  return "completed";
}

}  // namespace formation::core
