#pragma once
// Integration of the closed loop (docs/mathematics.md §2, §4, §6) with Boost.Odeint:
// adaptive Dormand–Prince 5(4) or fixed-step RK4, in the z or the ξ domain,
// never stepping silently across the avoidance radius.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "formation/core/dynamics.hpp"
#include "formation/core/interrupt.hpp"

namespace formation::core {

enum class simulation_domain { z, xi };
enum class integration_method { dormand_prince, rk4 };

struct simulation_sample;

struct simulation_options {
  simulation_domain domain = simulation_domain::z;
  integration_method method = integration_method::dormand_prince;
  // The run covers [start_time, start_time + duration]; the desired
  // formation is a function of absolute time, so a run can continue from
  // where another stopped (say, with a new formation: a retarget).
  double start_time = 0.0;
  double duration = 10.0;
  double sample_interval = 0.1;
  double absolute_tolerance = 1e-8;  // Dormand–Prince error control
  double relative_tolerance = 1e-8;
  double fixed_step = 1e-3;          // RK4 step
  double settling_tolerance = 1e-3;  // ‖z − z_d‖ below which the formation counts as settled
  long max_steps = 2'000'000;        // accepted + rejected steps, a bound on the work
  long max_samples = 200'000;
  double max_duration = 1e6;  // simulated seconds
  // Pairs at or inside this distance are collisions. Defaults to the
  // avoidance radius r when avoidance is on; give it to count the
  // collisions of a run without avoidance.
  std::optional<double> collision_radius;
  // Asked during the checks before the run and every few integrator steps;
  // when it fires simulate() throws core::interrupted (unlike a callback's
  // stop, which ends the run with its partial result).
  interrupt stop;
  // Given every sample as it joins the result, the last one of a diverging
  // or stopped run included (unlike the sample callback, which may stop a
  // run): a caller that keeps the trajectory elsewhere as it goes. What it
  // throws ends simulate() with that exception.
  std::function<void(const simulation_sample&)> sample_sink;
};

struct initial_condition {
  cvector positions;
  std::optional<cvector> velocities;  // double integrator; zero when absent
};

struct simulation_sample {
  double t = 0.0;
  cvector z;
  cvector xi;
  cvector velocity;           // ż (double integrator only; empty otherwise)
  double error = 0.0;         // ‖z − z_d(t)‖
  double min_distance = 0.0;  // min over pairs |z_i − z_j|
};

enum class stop_reason {
  completed,   // reached the duration
  callback,    // a callback asked to stop (streaming, cancellation)
  diverged,    // the error grew past 1e8 × max(1, its start) or overflowed
  step_limit,  // max_steps reached before the duration: the result is partial
};

// "completed", "cancelled" (callback), "diverged", "step_limit".
[[nodiscard]] std::string_view to_string(stop_reason reason) noexcept;

// An agent that ended farther than settling_tolerance from its goal, and why.
struct agent_shortfall {
  int agent = 0;
  double distance = 0.0;  // |z_i − z_d,i| at the end
  std::string reason;
};

struct simulation_summary {
  double final_error = 0.0;
  double tail_error = 0.0;  // max ‖z − z_d‖ over the last 10 % of the run
  std::optional<double> settling_time;
  double min_distance = 0.0;
  double min_distance_time = 0.0;
  // Contacts, checked at every accepted step: a pair coming to d ≤ the
  // collision radius counts once until it separates again.
  long collisions = 0;
  long avoidance_events = 0;  // a pair entering the detection radius R (avoidance on)
  long steps = 0;             // accepted
  long rejected_steps = 0;
  long barrier_rejections = 0;  // steps retried because they would have crossed r
  stop_reason stop = stop_reason::completed;
  std::vector<agent_shortfall> off_goal;  // agents not within settling_tolerance at the end
  std::vector<std::string> warnings;
};

struct simulation_result {
  std::vector<simulation_sample> samples;
  simulation_summary summary;
};

// Called at every sample; return false to stop the run early.
using sample_callback = std::function<bool(const simulation_sample&)>;
// Called every progress_interval accepted steps with the simulated time
// reached (progress = t / duration); return false to stop the run early.
using progress_callback = std::function<bool(double t, long steps)>;
inline constexpr long progress_interval = 1000;

// n positions drawn uniformly in the disc |z − center| ≤ radius, every pair
// farther apart than min_separation; deterministic for a seed. Throws
// precondition_error when the disc is too crowded to place them. `stop` is
// asked between agents.
[[nodiscard]] cvector random_positions(int n, std::uint64_t seed, double radius,
                                       double min_separation, complex center = 0.0,
                                       const interrupt& stop = {});

// The preconditions simulate() checks, for callers that want them checked
// before they start a run elsewhere (the API's background runs).
void validate_simulation(const formation_dynamics& dynamics, const initial_condition& initial,
                         const simulation_options& options);

[[nodiscard]] simulation_result simulate(const formation_dynamics& dynamics,
                                         const initial_condition& initial,
                                         const simulation_options& options,
                                         const sample_callback& on_sample = {},
                                         const progress_callback& on_progress = {});

}  // namespace formation::core
