#include "formation/core/simulation.hpp"

#include <algorithm>
#include <boost/numeric/odeint.hpp>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <sstream>

#include "formation/core/error.hpp"
#include "formation/core/neighbour_grid.hpp"
#include "pair_contacts.hpp"
#include "simulation_report.hpp"

namespace formation::core {
namespace {

namespace odeint = boost::numeric::odeint;
using state_type = std::vector<double>;  // re/im interleaved: std::complex is layout-compatible

Eigen::Map<const cvector> as_complex(const state_type& x) {
  return {reinterpret_cast<const complex*>(x.data()), static_cast<Eigen::Index>(x.size() / 2)};
}

state_type as_state(const cvector& v) {
  const auto* begin = reinterpret_cast<const double*>(v.data());
  return {begin, begin + 2 * v.size()};
}

// A first cell for exact min-distance searches: about one agent per cell.
double typical_spacing(const cvector& z) {
  const Eigen::VectorXd x = z.real();
  const Eigen::VectorXd y = z.imag();
  const double extent = std::max(x.maxCoeff() - x.minCoeff(), y.maxCoeff() - y.minCoeff());
  const double spacing = extent / std::sqrt(static_cast<double>(z.size()));
  return spacing > 0.0 && std::isfinite(spacing) ? spacing : 1.0;
}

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
    const double d = min_pair_distance(goal, typical_spacing(goal), grid);
    if (d < detection) {
      std::ostringstream msg;
      msg << "the desired formation brings two agents to distance " << d
          << " < detection radius " << detection << " at t = " << t
          << ": the avoidance potential acts there, so tracking and collision avoidance "
             "conflict and the formation is not an equilibrium";
      summary.warnings.push_back(msg.str());
      return;
    }
  }
}

}  // namespace

cvector random_positions(int n, std::uint64_t seed, double radius, double min_separation,
                         complex center, const interrupt& stop) {
  if (n < 1) throw precondition_error("n", "need at least one agent");
  if (!(std::isfinite(radius) && radius > 0.0)) {
    throw precondition_error("initial/random/radius", "radius must be a finite positive number");
  }
  if (!(std::isfinite(min_separation) && min_separation >= 0.0)) {
    throw precondition_error("initial/random/min_separation", "min_separation must be >= 0");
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
      throw precondition_error("initial/random/radius", msg.str());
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
  const Eigen::Index n = dynamics.size();
  const transform& phi = dynamics.phi();
  const bool second_order = dynamics.is_double();
  const cvector velocities = initial.velocities ? *initial.velocities : cvector::Zero(n);
  const bool in_xi = options.domain == simulation_domain::xi;
  simulation_result result;
  simulation_summary& summary = result.summary;
  const std::optional<avoidance_radii>& radii = dynamics.radii();
  const std::optional<double> barrier =
      radii ? std::optional<double>(radii->avoidance()) : std::nullopt;
  const std::optional<double> collision_radius =
      options.collision_radius ? options.collision_radius : barrier;
  if (radii) warn_if_desired_distance_below(dynamics, options, radii->detection(), summary);

  // The integrated state: positions (and velocities) in the chosen domain.
  cvector start(second_order ? 2 * n : n);
  start.head(n) = in_xi ? phi.apply(initial.positions) : cvector(initial.positions);
  if (second_order) start.tail(n) = in_xi ? phi.apply(velocities) : velocities;
  state_type x = as_state(start);

  neighbour_grid field_grid;  // the avoidance term's buffers, reused at every evaluation
  auto finite = [](const state_type& s) {
    return std::all_of(s.begin(), s.end(), [](double v) { return std::isfinite(v); });
  };
  auto system = [&](const state_type& s, state_type& dsdt, double t) {
    if (!finite(s)) {  // an overflowing trial state: let it through, caught after the step
      std::fill(dsdt.begin(), dsdt.end(), std::numeric_limits<double>::quiet_NaN());
      return;
    }
    const cvector state = as_complex(s);
    const cvector f =
        in_xi ? dynamics.field_xi(t, state, field_grid) : dynamics.field_z(t, state, field_grid);
    const auto* begin = reinterpret_cast<const double*>(f.data());
    std::copy(begin, begin + 2 * f.size(), dsdt.begin());
  };
  auto positions_of = [&](const state_type& s) -> cvector {
    const cvector head = as_complex(s).head(n);
    return in_xi ? phi.apply_inverse(head) : head;
  };

  // Per-step proximity scan, when there is a radius to watch. Positions are
  // taken as moving in straight lines over a step, and every pair's closest
  // approach on those segments is checked: a pair passing through each other
  // between two states (tunnelling) is caught, not only the end states. The
  // grid on the start positions has cells widened by twice the largest
  // displacement, so it holds every pair that comes within reach.
  const bool watch = collision_radius.has_value();
  const double reach = std::max(radii ? radii->detection() : 0.0, collision_radius.value_or(0.0));
  detail::contact_counter collisions(collision_radius.value_or(0.0), true);
  detail::contact_counter detections(radii ? radii->detection() : 0.0, false);
  neighbour_grid scan_grid;
  struct closest_approach {
    double distance = std::numeric_limits<double>::infinity();
    double fraction = 0.0;  // where on the step, 0 (start) to 1 (end)
    bool crossed = false;   // a pair outside r at the start came to d ≤ r
  };
  const double barrier2 = barrier ? *barrier * *barrier : -1.0;
  auto scan = [&](const cvector& from, const cvector& to) {
    closest_approach best;
    collisions.begin();
    detections.begin();
    const double moved = (to - from).cwiseAbs().maxCoeff();
    scan_grid.build(from, reach + 2.0 * moved);
    double best2 = std::numeric_limits<double>::infinity();
    scan_grid.for_each_close_pair([&](int i, int j, complex gap, double) {
      const complex change = (to(i) - to(j)) - gap;
      const double change2 = std::norm(change);
      // min over s ∈ [0, 1] of |start + s·change|²
      const double s =
          change2 > 0.0
              ? std::clamp(-(gap.real() * change.real() + gap.imag() * change.imag()) / change2,
                           0.0, 1.0)
              : 0.0;
      const double d2 = std::norm(gap + s * change);
      if (d2 < best2) {
        best2 = d2;
        best.fraction = s;
      }
      if (d2 <= barrier2 && std::norm(gap) > barrier2) best.crossed = true;
      collisions.add(i, j, d2);
      if (radii) detections.add(i, j, d2);
    });
    best.distance = std::sqrt(best2);
    return best;
  };
  long late_events = 0;  // avoidance events in the last 10 % of the duration
  auto commit_scan = [&](double t0, double t1, const closest_approach& nearest) {
    summary.collisions += collisions.commit();
    const long events = detections.commit();
    summary.avoidance_events += events;
    if (t1 >= options.start_time + 0.9 * options.duration) late_events += events;
    if (nearest.distance < summary.min_distance) {
      summary.min_distance = nearest.distance;
      summary.min_distance_time = t0 + nearest.fraction * (t1 - t0);
    }
  };

  summary.min_distance = std::numeric_limits<double>::infinity();
  double initial_error = 0.0;
  auto record = [&](double t, const state_type& s) {
    simulation_sample sample;
    sample.t = t;
    sample.z = positions_of(s);
    sample.xi = phi.apply(sample.z);
    if (second_order) {
      const cvector tail = as_complex(s).tail(n);
      sample.velocity = in_xi ? phi.apply_inverse(tail) : tail;
    }
    sample.error = (sample.z - dynamics.desired().desired(t).position).norm();
    sample.min_distance =
        min_pair_distance(sample.z, watch ? reach : typical_spacing(sample.z), scan_grid);
    if (sample.min_distance < summary.min_distance) {
      summary.min_distance = sample.min_distance;
      summary.min_distance_time = t;
    }
    if (result.samples.empty()) initial_error = sample.error;
    if (summary.stop == stop_reason::completed &&
        (!std::isfinite(sample.error) || sample.error > 1e8 * std::max(1.0, initial_error))) {
      summary.stop = stop_reason::diverged;
      std::ostringstream msg;
      msg << "diverged: the formation error grew from " << initial_error << " to " << sample.error
          << " by t = " << t << "; the run was stopped";
      summary.warnings.push_back(msg.str());
    }
    const bool go_on = summary.stop == stop_reason::completed && (!on_sample || on_sample(sample));
    if (!go_on && summary.stop == stop_reason::completed) summary.stop = stop_reason::callback;
    if (options.sample_sink) options.sample_sink(sample);
    result.samples.push_back(std::move(sample));
    return go_on;
  };

  // sample times k·interval, and the end of the run when it falls between
  const auto sample_count =
      static_cast<long>(std::ceil(options.duration / options.sample_interval - 1e-9));
  const double t0 = options.start_time;
  double t = t0;
  cvector here = positions_of(x);
  if (watch) commit_scan(t, t, scan(here, here));
  bool go_on = record(t, x);
  auto controlled = odeint::make_controlled(options.absolute_tolerance, options.relative_tolerance,
                                            odeint::runge_kutta_dopri5<state_type>());
  odeint::runge_kutta4<state_type> rk4;
  double dt = options.method == integration_method::rk4
                  ? options.fixed_step
                  : std::min(options.sample_interval, 1e-3 * options.duration);
  // A step that would end with a pair at d ≤ r is undone and retried with
  // half the step; under this floor it is taken and counted as a collision.
  const double min_dt = 1e-12 * options.duration;
  for (long k = 1; k <= sample_count && go_on; ++k) {
    const double target =
        t0 + std::min(options.duration, static_cast<double>(k) * options.sample_interval);
    while (t < target && go_on) {
      options.stop.check_every(summary.steps + summary.rejected_steps, 16, "the integration");
      if (summary.steps + summary.rejected_steps >= options.max_steps) {
        summary.stop = stop_reason::step_limit;
        std::ostringstream msg;
        msg << "step limit of " << options.max_steps << " reached at t = " << t
            << "; the run was stopped and its result is partial";
        summary.warnings.push_back(msg.str());
        go_on = false;
        break;
      }
      // land exactly on the sample time (within rounding of the step)
      double step = dt;
      const bool last_in_interval = step >= (target - t) * (1.0 - 1e-9);
      if (last_in_interval) step = target - t;
      state_type trial = x;
      double trial_t = t;
      if (options.method == integration_method::rk4) {
        rk4.do_step(system, trial, trial_t, step);
        trial_t += step;
      } else if (controlled.try_step(system, trial, trial_t, step) == odeint::fail) {
        ++summary.rejected_steps;
        dt = step;  // the controller's smaller proposal
        continue;
      }
      if (!finite(trial)) {
        // The state overflowed between two samples: a divergence the
        // sample check did not see yet. The last finite state is kept.
        summary.stop = stop_reason::diverged;
        std::ostringstream msg;
        msg << "diverged: the state overflowed in the step from t = " << t
            << "; the run was stopped";
        summary.warnings.push_back(msg.str());
        go_on = false;
        break;
      }
      closest_approach approach;
      cvector there;
      if (watch) {
        there = positions_of(trial);
        approach = scan(here, there);
        // Only pairs outside r at the start of the step count: one already
        // at or inside r (say, it started there) cannot be kept out by
        // rejecting steps; it is counted as a collision instead.
        if (approach.crossed && step > min_dt) {
          ++summary.barrier_rejections;
          ++summary.rejected_steps;
          dt = 0.5 * std::min(dt, target - t);
          continue;
        }
      }
      x = std::move(trial);
      t = last_in_interval ? target : trial_t;  // land exactly on the sample time
      ++summary.steps;
      if (watch) {
        commit_scan(t - step, t, approach);
        here = std::move(there);
      }
      // Dormand–Prince: the controller's proposal; RK4: back to the fixed step
      dt = options.method == integration_method::dormand_prince ? step : options.fixed_step;
      if (on_progress && summary.steps % progress_interval == 0 && !on_progress(t, summary.steps)) {
        summary.stop = stop_reason::callback;
        go_on = false;
      }
    }
    // a sample at the reached time, also when the run stops between samples
    if (go_on || t > result.samples.back().t) {
      go_on = record(t, x) && go_on;
    }
  }
  detail::finish_summary(dynamics, options, late_events, result);
  return result;
}

}  // namespace formation::core
