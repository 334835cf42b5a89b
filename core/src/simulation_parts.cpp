#include "simulation_parts.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace formation::core::detail {
namespace {

Eigen::Map<const cvector> as_complex(const state_type& x) {
  return {reinterpret_cast<const complex*>(x.data()), static_cast<Eigen::Index>(x.size() / 2)};
}

state_type as_state(const cvector& v) {
  const auto* begin = reinterpret_cast<const double*>(v.data());
  return {begin, begin + 2 * v.size()};
}

}  // namespace

bool finite(const state_type& s) {
  return std::all_of(s.begin(), s.end(), [](double v) { return std::isfinite(v); });
}

double typical_spacing(const cvector& z) {
  const Eigen::VectorXd x = z.real();
  const Eigen::VectorXd y = z.imag();
  const double extent = std::max(x.maxCoeff() - x.minCoeff(), y.maxCoeff() - y.minCoeff());
  const double spacing = extent / std::sqrt(static_cast<double>(z.size()));
  return spacing > 0.0 && std::isfinite(spacing) ? spacing : 1.0;
}

state_mapping::state_mapping(const formation_dynamics& dynamics, simulation_domain domain)
    : dynamics_(dynamics), in_xi_(domain == simulation_domain::xi), n_(dynamics.size()) {}

state_type state_mapping::initial_state(const initial_condition& initial) const {
  const transform& phi = dynamics_.phi();
  cvector start(dynamics_.is_double() ? 2 * n_ : n_);
  start.head(n_) = in_xi_ ? phi.apply(initial.positions) : cvector(initial.positions);
  if (dynamics_.is_double()) {
    const cvector velocities = initial.velocities ? *initial.velocities : cvector::Zero(n_);
    start.tail(n_) = in_xi_ ? phi.apply(velocities) : velocities;
  }
  return as_state(start);
}

cvector state_mapping::positions(const state_type& s) const {
  const cvector head = as_complex(s).head(n_);
  return in_xi_ ? dynamics_.phi().apply_inverse(head) : head;
}

cvector state_mapping::velocities(const state_type& s) const {
  const cvector tail = as_complex(s).tail(n_);
  return in_xi_ ? dynamics_.phi().apply_inverse(tail) : tail;
}

void state_mapping::field(const state_type& s, state_type& dsdt, double t) {
  if (!finite(s)) {
    std::fill(dsdt.begin(), dsdt.end(), std::numeric_limits<double>::quiet_NaN());
    return;
  }
  const cvector state = as_complex(s);
  const cvector f =
      in_xi_ ? dynamics_.field_xi(t, state, grid_) : dynamics_.field_z(t, state, grid_);
  const auto* begin = reinterpret_cast<const double*>(f.data());
  std::copy(begin, begin + 2 * f.size(), dsdt.begin());
}

proximity_scan::proximity_scan(const std::optional<avoidance_radii>& radii,
                               const simulation_options& options)
    : watching_(options.collision_radius || radii),
      avoiding_(radii.has_value()),
      barrier2_(radii ? radii->avoidance() * radii->avoidance() : -1.0),
      reach_(std::max(radii ? radii->detection() : 0.0,
                      options.collision_radius.value_or(radii ? radii->avoidance() : 0.0))),
      late_from_(options.start_time + 0.9 * options.duration),
      collisions_(options.collision_radius.value_or(radii ? radii->avoidance() : 0.0), true),
      detections_(radii ? radii->detection() : 0.0, false) {}

double proximity_scan::sample_cell(const cvector& z) const {
  return watching_ ? reach_ : typical_spacing(z);
}

// The grid on the start positions has cells widened by twice the largest
// displacement, so it holds every pair that comes within reach.
closest_approach proximity_scan::scan(const cvector& from, const cvector& to) {
  closest_approach best;
  collisions_.begin();
  detections_.begin();
  const double moved = (to - from).cwiseAbs().maxCoeff();
  grid_.build(from, reach_ + 2.0 * moved);
  double best2 = std::numeric_limits<double>::infinity();
  grid_.for_each_close_pair([&](int i, int j, complex gap, double) {
    const complex change = (to(i) - to(j)) - gap;
    const double change2 = std::norm(change);
    // min over s ∈ [0, 1] of |gap + s·change|²
    const double s =
        change2 > 0.0
            ? std::clamp(-(gap.real() * change.real() + gap.imag() * change.imag()) / change2, 0.0,
                         1.0)
            : 0.0;
    const double d2 = std::norm(gap + s * change);
    if (d2 < best2) {
      best2 = d2;
      best.fraction = s;
    }
    if (d2 <= barrier2_ && std::norm(gap) > barrier2_) best.crossed = true;
    collisions_.add(i, j, d2);
    if (avoiding_) detections_.add(i, j, d2);
  });
  best.distance = std::sqrt(best2);
  return best;
}

void proximity_scan::commit(double t0, double t1, const closest_approach& nearest,
                            simulation_summary& summary) {
  summary.collisions += collisions_.commit();
  const long events = detections_.commit();
  summary.avoidance_events += events;
  if (t1 >= late_from_) late_events_ += events;
  if (nearest.distance < summary.min_distance) {
    summary.min_distance = nearest.distance;
    summary.min_distance_time = t0 + nearest.fraction * (t1 - t0);
  }
}

sampler::sampler(const formation_dynamics& dynamics, const state_mapping& mapping,
                 proximity_scan& proximity, const simulation_options& options,
                 const sample_callback& on_sample, simulation_result& result)
    : dynamics_(dynamics),
      mapping_(mapping),
      proximity_(proximity),
      options_(options),
      on_sample_(on_sample),
      result_(result) {}

bool sampler::record(double t, const state_type& s) {
  simulation_summary& summary = result_.summary;
  simulation_sample sample;
  sample.t = t;
  sample.z = mapping_.positions(s);
  sample.xi = dynamics_.phi().apply(sample.z);
  if (dynamics_.is_double()) sample.velocity = mapping_.velocities(s);
  sample.error = (sample.z - dynamics_.desired().desired(t).position).norm();
  sample.min_distance =
      min_pair_distance(sample.z, proximity_.sample_cell(sample.z), proximity_.grid());
  if (sample.min_distance < summary.min_distance) {
    summary.min_distance = sample.min_distance;
    summary.min_distance_time = t;
  }
  if (result_.samples.empty()) initial_error_ = sample.error;
  if (summary.stop == stop_reason::completed &&
      (!std::isfinite(sample.error) || sample.error > 1e8 * std::max(1.0, initial_error_))) {
    summary.stop = stop_reason::diverged;
    std::ostringstream msg;
    msg << "diverged: the formation error grew from " << initial_error_ << " to " << sample.error
        << " by t = " << t << "; the run was stopped";
    summary.warnings.push_back(msg.str());
  }
  const bool go_on = summary.stop == stop_reason::completed && (!on_sample_ || on_sample_(sample));
  if (!go_on && summary.stop == stop_reason::completed) summary.stop = stop_reason::callback;
  if (options_.sample_sink) options_.sample_sink(sample);
  result_.samples.push_back(std::move(sample));
  return go_on;
}

}  // namespace formation::core::detail
