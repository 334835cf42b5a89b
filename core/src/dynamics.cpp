#include "formation/core/dynamics.hpp"

#include <string>
#include <utility>

#include "formation/core/error.hpp"
#include "formation/core/pairing.hpp"

namespace formation::core {
namespace {

void require_entries(const cvector& v, int n, const char* field) {
  if (v.size() != n) {
    throw precondition_error(field, std::string(field) + " has " + std::to_string(v.size()) +
                                        " entries, expected " + std::to_string(n));
  }
  require_finite(v, field);
}

}  // namespace

formation_dynamics::formation_dynamics(transform phi, cvector d, desired_formation desired,
                                       std::optional<avoidance_radii> radii,
                                       std::optional<cvector> d2, std::vector<int> pairing)
    : phi_(std::move(phi)),
      d_(std::move(d)),
      d2_(std::move(d2)),
      desired_(std::move(desired)),
      radii_(radii),
      pairing_(std::move(pairing)) {
  require_entries(d_, phi_.size(), "d");
  if (pairing_.empty()) pairing_ = identity_pairing(phi_.size());
  require_pairing(pairing_, phi_.size(), "pairing");
  paired_ = !is_identity(pairing_);
  if (d2_) require_entries(*d2_, phi_.size(), "d2");
  if (desired_.size() != phi_.size()) {
    throw precondition_error("formation",
                             "the formation has " + std::to_string(desired_.size()) +
                                 " points, the transform n = " + std::to_string(phi_.size()));
  }
}

const cvector& formation_dynamics::gain_diagonal(bool velocity_gain) const {
  if (!velocity_gain) return d_;
  if (!d2_) throw precondition_error("d2", "a velocity gain needs the double integrator's D2");
  return *d2_;
}

cvector formation_dynamics::apply_gain_z(const cvector& e, bool velocity_gain) const {
  const cvector& d = gain_diagonal(velocity_gain);
  if (!paired_) return phi_.apply_inverse(d.cwiseProduct(e));
  return phi_.apply_inverse(d.cwiseProduct(apply_pairing(pairing_, e)));
}

cvector formation_dynamics::apply_gain_xi(const cvector& e, bool velocity_gain) const {
  const cvector& d = gain_diagonal(velocity_gain);
  if (!paired_) return d.cwiseProduct(phi_.apply_inverse(e));
  return d.cwiseProduct(apply_pairing(pairing_, phi_.apply_inverse(e)));
}

cmatrix formation_dynamics::gain_z(bool velocity_gain) const {
  return paired_gain(phi_.inverse(), gain_diagonal(velocity_gain), pairing_);
}

cmatrix formation_dynamics::gain_xi(bool velocity_gain) const {
  return gain_diagonal(velocity_gain).asDiagonal() * permuted_rows(phi_.inverse(), pairing_);
}

void formation_dynamics::add_avoidance(const cvector& z, neighbour_grid& grid,
                                       Eigen::Ref<cvector> acc) const {
  if (radii_) add_avoidance_input(z, *radii_, grid, acc);
}

cvector formation_dynamics::field_z(double t, const cvector& state) const {
  neighbour_grid grid;
  return field_z(t, state, grid);
}

cvector formation_dynamics::field_xi(double t, const cvector& state) const {
  neighbour_grid grid;
  return field_xi(t, state, grid);
}

cvector formation_dynamics::field_z(double t, const cvector& state, neighbour_grid& grid) const {
  const Eigen::Index n = size();
  require_entries(state, static_cast<int>(is_double() ? 2 * n : n), "state");
  const formation_state want = desired_.desired(t);
  if (!is_double()) {
    cvector out = -apply_gain_z(state - want.position) + want.velocity;
    add_avoidance(state, grid, out);
    return out;
  }
  const cvector z = state.head(n);
  const cvector v = state.tail(n);
  cvector out(2 * n);
  out.head(n) = v;
  out.tail(n) =
      -apply_gain_z(z - want.position) - apply_gain_z(v - want.velocity, true) + want.acceleration;
  add_avoidance(z, grid, out.tail(n));
  return out;
}

cvector formation_dynamics::field_xi(double t, const cvector& state, neighbour_grid& grid) const {
  const Eigen::Index n = size();
  require_entries(state, static_cast<int>(is_double() ? 2 * n : n), "state");
  const formation_state want = desired_.desired(t);
  const cvector xi = state.head(n);
  // Φ u_a(Φ⁻¹ξ): the avoidance input is computed where distances live, in z.
  cvector avoid = cvector::Zero(n);
  if (radii_) {
    add_avoidance(phi_.apply_inverse(xi), grid, avoid);
    avoid = phi_.apply(avoid);
  }
  if (!is_double()) {
    return -apply_gain_xi(xi - phi_.apply(want.position)) + phi_.apply(want.velocity) + avoid;
  }
  const cvector w = state.tail(n);
  cvector out(2 * n);
  out.head(n) = w;
  out.tail(n) = -apply_gain_xi(xi - phi_.apply(want.position)) -
                apply_gain_xi(w - phi_.apply(want.velocity), true) + phi_.apply(want.acceleration) +
                avoid;
  return out;
}

}  // namespace formation::core
