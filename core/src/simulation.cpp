#include "formation/core/simulation.hpp"

#include <algorithm>
#include <boost/numeric/odeint.hpp>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <sstream>

#include "formation/core/error.hpp"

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

double min_pair_distance(const cvector& z) {
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    for (Eigen::Index j = i + 1; j < z.size(); ++j) best = std::min(best, std::abs(z(i) - z(j)));
  }
  return best;
}

void check_options(const simulation_options& o) {
  auto positive = [](double v, const char* field) {
    if (!(std::isfinite(v) && v > 0.0)) {
      throw precondition_error(field, std::string(field) + " must be a finite positive number");
    }
  };
  positive(o.duration, "duration");
  positive(o.sample_interval, "sample_interval");
  positive(o.absolute_tolerance, "tolerance");
  positive(o.relative_tolerance, "tolerance");
  positive(o.fixed_step, "fixed_step");
  positive(o.settling_tolerance, "settling_tolerance");
  const double samples = std::ceil(o.duration / o.sample_interval) + 1.0;
  if (samples > static_cast<double>(o.max_samples)) {
    std::ostringstream msg;
    msg << "duration / sample_interval gives " << samples << " samples, over the limit of "
        << o.max_samples;
    throw precondition_error("sample_interval", msg.str());
  }
}

// MATH.md §5: a formation that shrinks below r (e.g. s = B sin ωt) makes
// tracking and avoidance fight; it is a valid input, said in a warning.
void warn_if_desired_distance_below(const formation_dynamics& dynamics,
                                    const simulation_options& options, double r,
                                    simulation_summary& summary) {
  const double step = options.sample_interval / 4.0;
  for (double t = 0.0; t <= options.duration; t += step) {
    const double d = min_pair_distance(dynamics.desired().desired(t).position);
    if (d < r) {
      std::ostringstream msg;
      msg << "the desired formation brings two agents to distance " << d << " < avoidance radius "
          << r << " at t = " << t << ": tracking and collision avoidance conflict there";
      summary.warnings.push_back(msg.str());
      return;
    }
  }
}

}  // namespace

cvector random_positions(int n, std::uint64_t seed, double radius, double min_separation,
                         complex center) {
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

simulation_result simulate(const formation_dynamics& dynamics, const initial_condition& initial,
                           const simulation_options& options, const sample_callback& on_sample) {
  check_options(options);
  const Eigen::Index n = dynamics.size();
  const transform& phi = dynamics.phi();
  if (initial.positions.size() != n) {
    throw precondition_error("initial/positions", "expected " + std::to_string(n) + " positions");
  }
  require_finite(initial.positions, "initial/positions");
  const bool second_order = dynamics.is_double();
  cvector velocities = cvector::Zero(n);
  if (initial.velocities) {
    if (!second_order) {
      throw precondition_error("initial/velocities", "velocities need double-integrator dynamics");
    }
    if (initial.velocities->size() != n) {
      throw precondition_error("initial/velocities",
                               "expected " + std::to_string(n) + " velocities");
    }
    require_finite(*initial.velocities, "initial/velocities");
    velocities = *initial.velocities;
  }
  const bool in_xi = options.domain == simulation_domain::xi;
  simulation_result result;
  const std::optional<double> avoidance_radius = dynamics.avoidance_radius();

  if (avoidance_radius)
    warn_if_desired_distance_below(dynamics, options, *avoidance_radius, result.summary);

  // The integrated state: positions (and velocities) in the chosen domain.
  cvector start(second_order ? 2 * n : n);
  start.head(n) = in_xi ? phi.apply(initial.positions) : cvector(initial.positions);
  if (second_order) start.tail(n) = in_xi ? phi.apply(velocities) : velocities;
  state_type x = as_state(start);

  auto system = [&](const state_type& s, state_type& dsdt, double t) {
    const cvector f =
        in_xi ? dynamics.field_xi(t, as_complex(s)) : dynamics.field_z(t, as_complex(s));
    const auto* begin = reinterpret_cast<const double*>(f.data());
    std::copy(begin, begin + 2 * f.size(), dsdt.begin());
  };
  auto positions_of = [&](const state_type& s) -> cvector {
    const cvector head = as_complex(s).head(n);
    return in_xi ? phi.apply_inverse(head) : head;
  };

  simulation_summary& summary = result.summary;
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
    sample.min_distance = min_pair_distance(sample.z);
    if (sample.min_distance < summary.min_distance) {
      summary.min_distance = sample.min_distance;
      summary.min_distance_time = t;
    }
    if (avoidance_radius && sample.min_distance <= *avoidance_radius) ++summary.collisions;
    if (result.samples.empty()) initial_error = sample.error;
    if (!std::isfinite(sample.error) || sample.error > 1e8 * std::max(1.0, initial_error)) {
      summary.diverged = true;
      std::ostringstream msg;
      msg << "diverged: the formation error grew from " << initial_error << " to " << sample.error
          << " by t = " << t << "; the run was stopped";
      summary.warnings.push_back(msg.str());
    }
    const bool go_on = (!on_sample || on_sample(sample)) && !summary.diverged;
    result.samples.push_back(std::move(sample));
    return go_on;
  };

  // sample times k·interval, and the end of the run when it falls between
  const auto sample_count =
      static_cast<long>(std::ceil(options.duration / options.sample_interval - 1e-9));
  double t = 0.0;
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
  double current_min = min_pair_distance(positions_of(x));
  for (long k = 1; k <= sample_count && go_on; ++k) {
    const double target =
        std::min(options.duration, static_cast<double>(k) * options.sample_interval);
    while (t < target) {
      if (summary.steps + summary.rejected_steps >= options.max_steps) {
        std::ostringstream msg;
        msg << "step limit of " << options.max_steps << " reached at t = " << t;
        throw precondition_error("max_steps", msg.str());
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
      if (avoidance_radius && current_min > *avoidance_radius && step > min_dt &&
          min_pair_distance(positions_of(trial)) <= *avoidance_radius) {
        ++summary.barrier_rejections;
        ++summary.rejected_steps;
        dt = 0.5 * std::min(dt, target - t);
        continue;
      }
      x = std::move(trial);
      t = last_in_interval ? target : trial_t;  // land exactly on the sample time
      ++summary.steps;
      if (avoidance_radius) current_min = min_pair_distance(positions_of(x));
      // Dormand–Prince: the controller's proposal; RK4: back to the fixed step
      dt = options.method == integration_method::dormand_prince ? step : options.fixed_step;
    }
    go_on = record(t, x);
  }
  summary.stopped_early = !go_on && !summary.diverged;

  const simulation_sample& last = result.samples.back();
  summary.final_error = last.error;
  const double tail_start = 0.9 * last.t;
  for (const auto& s : result.samples) {
    if (s.t >= tail_start) summary.tail_error = std::max(summary.tail_error, s.error);
  }
  for (auto it = result.samples.rbegin(); it != result.samples.rend(); ++it) {
    if (it->error > options.settling_tolerance) break;
    summary.settling_time = it->t;
  }
  if (summary.collisions > 0) {
    summary.warnings.push_back(std::to_string(summary.collisions) +
                               " samples with a pair at or inside the avoidance radius");
  }
  return result;
}

}  // namespace formation::core
