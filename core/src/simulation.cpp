#include "formation/core/simulation.hpp"

#include <algorithm>
#include <boost/numeric/odeint.hpp>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <utility>

#include "formation/core/error.hpp"
#include "formation/core/neighbour_grid.hpp"
#include "simulation_parts.hpp"
#include "simulation_report.hpp"

namespace formation::core {
namespace {

namespace odeint = boost::numeric::odeint;
using detail::state_type;

void check_options(const simulation_options& o) {
  auto positive = [](double v, const char* field) {
    if (!(std::isfinite(v) && v > 0.0)) {
      throw precondition_error(field, std::string(field) + " must be a finite positive number");
    }
  };
  positive(o.duration, "duration");
  if (!std::isfinite(o.start_time)) {
    throw precondition_error("start_time", "start_time must be a finite number");
  }
  if (o.duration > o.max_duration) {
    std::ostringstream msg;
    msg << "duration " << o.duration << " exceeds the limit of " << o.max_duration << " s";
    throw precondition_error("duration", msg.str());
  }
  positive(o.sample_interval, "sample_interval");
  positive(o.absolute_tolerance, "tolerance");
  positive(o.relative_tolerance, "tolerance");
  positive(o.fixed_step, "fixed_step");
  positive(o.settling_tolerance, "settling_tolerance");
  if (o.collision_radius) positive(*o.collision_radius, "collision_radius");
  if (o.max_steps < 1) throw precondition_error("max_steps", "max_steps must be at least 1");
  const double samples = std::ceil(o.duration / o.sample_interval) + 1.0;
  if (samples > static_cast<double>(o.max_samples)) {
    std::ostringstream msg;
    msg << "duration / sample_interval gives " << samples << " samples, over the limit of "
        << o.max_samples;
    throw precondition_error("sample_interval", msg.str());
  }
}

// docs/mathematics.md §4–5: the avoidance potential acts on every pair closer than the
// detection radius R, so a desired formation with such a pair is not an
// equilibrium of the avoiding loop (e.g. s = B sin ωt shrinking through 0):
// tracking and avoidance fight there. It is a valid input, said in a warning.
void warn_if_desired_distance_below(const formation_dynamics& dynamics,
                                    const simulation_options& options, double detection,
                                    simulation_summary& summary) {
  const double step = options.sample_interval / 4.0;
  neighbour_grid grid;
  long checked = 0;
  for (double t = options.start_time; t <= options.start_time + options.duration; t += step) {
    options.stop.check_every(checked++, 8, "the check of the desired formation");
    const cvector goal = dynamics.desired().desired(t).position;
    const double d = min_pair_distance(goal, detail::typical_spacing(goal), grid);
    if (d < detection) {
      std::ostringstream msg;
      msg << "the desired formation brings two agents to distance " << d << " < detection radius "
          << detection << " at t = " << t
          << ": the avoidance potential acts there, so tracking and collision avoidance "
             "conflict and the formation is not an equilibrium";
      summary.warnings.push_back(msg.str());
      return;
    }
  }
}

// The step loop of simulate(): Dormand–Prince with error control, or RK4
// with a fixed step, landing exactly on every sample time and never
// stepping silently across the avoidance radius.
class integrator {
 public:
  integrator(detail::state_mapping& mapping, detail::proximity_scan& proximity,
             const simulation_options& options, const progress_callback& on_progress,
             simulation_summary& summary, state_type start)
      : mapping_(mapping),
        proximity_(proximity),
        options_(options),
        on_progress_(on_progress),
        summary_(summary),
        x_(std::move(start)),
        t_(options.start_time),
        here_(mapping.positions(x_)),
        controlled_(odeint::make_controlled(options.absolute_tolerance, options.relative_tolerance,
                                            odeint::runge_kutta_dopri5<state_type>())),
        dt_(options.method == integration_method::rk4
                ? options.fixed_step
                : std::min(options.sample_interval, 1e-3 * options.duration)),
        min_dt_(1e-12 * options.duration) {
    if (proximity_.watching()) proximity_.commit(t_, t_, proximity_.scan(here_, here_), summary_);
  }

  [[nodiscard]] double time() const noexcept { return t_; }
  [[nodiscard]] const state_type& state() const noexcept { return x_; }

  // Steps until t = target; false when the run must stop (step limit,
  // overflow, progress callback).
  bool advance_to(double target) {
    while (t_ < target) {
      options_.stop.check_every(summary_.steps + summary_.rejected_steps, 16, "the integration");
      if (summary_.steps + summary_.rejected_steps >= options_.max_steps) {
        std::ostringstream msg;
        msg << "step limit of " << options_.max_steps << " reached at t = " << t_
            << "; the run was stopped and its result is partial";
        return stop(stop_reason::step_limit, msg.str());
      }
      if (!step_towards(target)) return false;
    }
    return true;
  }

 private:
  // One attempt: a rejected step shrinks dt and returns true; an accepted
  // one moves the state.
  bool step_towards(double target) {
    double step = dt_;
    const bool last_in_interval = step >= (target - t_) * (1.0 - 1e-9);
    if (last_in_interval) step = target - t_;
    state_type trial = x_;
    double trial_t = t_;
    auto system = [this](const state_type& s, state_type& dsdt, double t) {
      mapping_.field(s, dsdt, t);
    };
    if (options_.method == integration_method::rk4) {
      rk4_.do_step(system, trial, trial_t, step);
      trial_t += step;
    } else if (controlled_.try_step(system, trial, trial_t, step) == odeint::fail) {
      ++summary_.rejected_steps;
      dt_ = step;  // the controller's smaller proposal
      return true;
    }
    if (!detail::finite(trial)) {
      // The state overflowed between two samples: a divergence the sample
      // check did not see yet. The last finite state is kept.
      std::ostringstream msg;
      msg << "diverged: the state overflowed in the step from t = " << t_
          << "; the run was stopped";
      return stop(stop_reason::diverged, msg.str());
    }
    detail::closest_approach approach;
    cvector there;
    if (proximity_.watching()) {
      there = mapping_.positions(trial);
      approach = proximity_.scan(here_, there);
      // Only pairs outside r at the start of the step count: one already at
      // or inside r (say, it started there) cannot be kept out by rejecting
      // steps; it is counted as a collision instead. Under min_dt_ the step
      // is taken and counted as a collision too.
      if (approach.crossed && step > min_dt_) {
        ++summary_.barrier_rejections;
        ++summary_.rejected_steps;
        dt_ = 0.5 * std::min(dt_, target - t_);
        return true;
      }
    }
    x_ = std::move(trial);
    t_ = last_in_interval ? target : trial_t;  // land exactly on the sample time
    ++summary_.steps;
    if (proximity_.watching()) {
      proximity_.commit(t_ - step, t_, approach, summary_);
      here_ = std::move(there);
    }
    // Dormand–Prince: the controller's proposal; RK4: back to the fixed step.
    dt_ = options_.method == integration_method::dormand_prince ? step : options_.fixed_step;
    if (on_progress_ && summary_.steps % progress_interval == 0 &&
        !on_progress_(t_, summary_.steps)) {
      summary_.stop = stop_reason::callback;
      return false;
    }
    return true;
  }

  bool stop(stop_reason reason, std::string warning) {
    summary_.stop = reason;
    summary_.warnings.push_back(std::move(warning));
    return false;
  }

  detail::state_mapping& mapping_;
  detail::proximity_scan& proximity_;
  const simulation_options& options_;
  const progress_callback& on_progress_;
  simulation_summary& summary_;
  state_type x_;
  double t_;
  cvector here_;  // positions at t_, when watching
  odeint::controlled_runge_kutta<odeint::runge_kutta_dopri5<state_type>> controlled_;
  odeint::runge_kutta4<state_type> rk4_;
  double dt_;
  double min_dt_;
};

}  // namespace

cvector random_positions(int n, std::uint64_t seed, double radius, double min_separation,
                         complex center, const interrupt& stop) {
  if (n < 1) throw precondition_error("n", "need at least one agent");
  if (!(std::isfinite(radius) && radius > 0.0)) {
    throw precondition_error("radius", "radius must be a finite positive number");
  }
  if (!(std::isfinite(min_separation) && min_separation >= 0.0)) {
    throw precondition_error("min_separation", "min_separation must be >= 0");
  }
  std::mt19937_64 engine(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  cvector z(n);
  const long attempts_per_agent = 10000;
  for (int i = 0; i < n; ++i) {
    stop.check_every(i, 8, "the random initial positions");
    bool placed = false;
    for (long attempt = 0; attempt < attempts_per_agent && !placed; ++attempt) {
      // uniform in the disc: radius·√u, angle 2πv
      const complex candidate = center + std::polar(radius * std::sqrt(unit(engine)),
                                                    2.0 * std::numbers::pi * unit(engine));
      placed = true;
      for (int j = 0; j < i && placed; ++j) placed = std::abs(candidate - z(j)) > min_separation;
      if (placed) z(i) = candidate;
    }
    if (!placed) {
      std::ostringstream msg;
      msg << "could not place " << n << " agents " << min_separation
          << " apart in a disc of radius " << radius << " (agent " << i << " failed)";
      throw precondition_error("radius", msg.str());
    }
  }
  return z;
}

void validate_simulation(const formation_dynamics& dynamics, const initial_condition& initial,
                         const simulation_options& options) {
  check_options(options);
  const Eigen::Index n = dynamics.size();
  if (initial.positions.size() != n) {
    throw precondition_error("initial/positions", "expected " + std::to_string(n) + " positions");
  }
  require_finite(initial.positions, "initial/positions");
  if (initial.velocities) {
    if (!dynamics.is_double()) {
      throw precondition_error("initial/velocities", "velocities need double-integrator dynamics");
    }
    if (initial.velocities->size() != n) {
      throw precondition_error("initial/velocities",
                               "expected " + std::to_string(n) + " velocities");
    }
    require_finite(*initial.velocities, "initial/velocities");
  }
}

simulation_result simulate(const formation_dynamics& dynamics, const initial_condition& initial,
                           const simulation_options& options, const sample_callback& on_sample,
                           const progress_callback& on_progress) {
  validate_simulation(dynamics, initial, options);
  simulation_result result;
  simulation_summary& summary = result.summary;
  summary.min_distance = std::numeric_limits<double>::infinity();
  const std::optional<avoidance_radii>& radii = dynamics.radii();
  if (radii) warn_if_desired_distance_below(dynamics, options, radii->detection(), summary);
  detail::state_mapping mapping(dynamics, options.domain);
  detail::proximity_scan proximity(radii, options);
  detail::sampler samples(dynamics, mapping, proximity, options, on_sample, result);
  integrator run(mapping, proximity, options, on_progress, summary, mapping.initial_state(initial));
  bool go_on = samples.record(run.time(), run.state());
  // Sample times start + k·interval, and the end of the run when it falls between.
  const auto sample_count =
      static_cast<long>(std::ceil(options.duration / options.sample_interval - 1e-9));
  for (long k = 1; k <= sample_count && go_on; ++k) {
    const double offset =
        std::min(options.duration, static_cast<double>(k) * options.sample_interval);
    const double target = options.start_time + offset;
    go_on = run.advance_to(target);
    // A sample at the reached time, also when the run stops between samples.
    if (go_on || run.time() > result.samples.back().t) {
      go_on = samples.record(run.time(), run.state()) && go_on;
    }
  }
  detail::finish_summary(dynamics, options, proximity.late_events(), result);
  return result;
}

}  // namespace formation::core
