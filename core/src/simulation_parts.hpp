#pragma once
// Internal: the pieces simulate() is made of (simulation.cpp). The state in
// the chosen domain and its field, the per-step proximity scan that keeps
// the avoidance barrier and counts contacts, and the sampler that watches
// for divergence.
#include <optional>
#include <vector>

#include "formation/core/dynamics.hpp"
#include "formation/core/neighbour_grid.hpp"
#include "formation/core/simulation.hpp"
#include "pair_contacts.hpp"

namespace formation::core::detail {

// Positions (then velocities, for a double integrator) in the integrated
// domain, real and imaginary parts interleaved.
using state_type = std::vector<double>;

[[nodiscard]] bool finite(const state_type& s);

// A first cell for exact min-distance searches: about one agent per cell.
[[nodiscard]] double typical_spacing(const cvector& z);

// The integrated state in the z or the ξ domain (docs/mathematics.md §6).
class state_mapping {
 public:
  state_mapping(const formation_dynamics& dynamics, simulation_domain domain);

  [[nodiscard]] state_type initial_state(const initial_condition& initial) const;
  [[nodiscard]] cvector positions(const state_type& s) const;   // z, in either domain
  [[nodiscard]] cvector velocities(const state_type& s) const;  // ż (double integrator)
  // dsdt = the closed-loop field at (t, s); NaN everywhere when s is not
  // finite (an overflowing trial state, caught after the step).
  void field(const state_type& s, state_type& dsdt, double t);

 private:
  const formation_dynamics& dynamics_;
  bool in_xi_;
  Eigen::Index n_;
  neighbour_grid grid_;  // the avoidance term's buffers, reused at every evaluation
};

struct closest_approach {
  double distance = 0.0;  // the smallest pair distance over the step
  double fraction = 0.0;  // where on the step, 0 (start) to 1 (end)
  bool crossed = false;   // a pair outside r at the start came to d ≤ r
};

// The proximity scan of every step, when there is a radius to watch (the
// avoidance radius r, or options.collision_radius). Positions are taken as
// moving in straight lines over a step, and every pair's closest approach on
// those segments is checked, so a pair passing through each other between
// two states (tunnelling) is caught, not only the end states.
class proximity_scan {
 public:
  proximity_scan(const std::optional<avoidance_radii>& radii, const simulation_options& options);

  [[nodiscard]] bool watching() const noexcept { return watching_; }
  // The first cell of a sample's min-distance search.
  [[nodiscard]] double sample_cell(const cvector& z) const;
  [[nodiscard]] neighbour_grid& grid() noexcept { return grid_; }

  [[nodiscard]] closest_approach scan(const cvector& from, const cvector& to);
  // The contacts of the last scan, over [t0, t1], into the summary.
  void commit(double t0, double t1, const closest_approach& nearest, simulation_summary& summary);
  // Avoidance events in the last 10 % of the duration.
  [[nodiscard]] long late_events() const noexcept { return late_events_; }

 private:
  bool watching_;
  bool avoiding_;
  double barrier2_;  // r², or −1 without avoidance
  double reach_;     // max(R, collision radius)
  double late_from_;
  contact_counter collisions_;
  contact_counter detections_;
  neighbour_grid grid_;
  long late_events_ = 0;
};

// Turns states into samples: positions in z, the error, the closest pair;
// stops a run whose error grows past 1e8 × max(1, its start), and hands each
// sample to the callback and the sink.
class sampler {
 public:
  sampler(const formation_dynamics& dynamics, const state_mapping& mapping,
          proximity_scan& proximity, const simulation_options& options,
          const sample_callback& on_sample, simulation_result& result);
  // Records the sample at (t, s); false when the run must stop.
  bool record(double t, const state_type& s);

 private:
  const formation_dynamics& dynamics_;
  const state_mapping& mapping_;
  proximity_scan& proximity_;
  const simulation_options& options_;
  const sample_callback& on_sample_;
  simulation_result& result_;
  double initial_error_ = 0.0;
};

}  // namespace formation::core::detail
