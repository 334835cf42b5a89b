#include "formation/core/formation.hpp"

#include <cmath>
#include <numbers>
#include <string>
#include <utility>

#include "formation/core/error.hpp"

namespace formation::core {

desired_formation::desired_formation(cvector basis_points, time_function scale,
                                     time_function rotation, time_function centroid_x,
                                     time_function centroid_y)
    : basis_(std::move(basis_points)),
      scale_(std::move(scale)),
      rotation_(std::move(rotation)),
      centroid_x_(std::move(centroid_x)),
      centroid_y_(std::move(centroid_y)) {
  if (basis_.size() < 2) {
    throw precondition_error(
        "points", "a formation needs at least 2 points, got " + std::to_string(basis_.size()));
  }
  require_finite(basis_, "points");
  centred_ = basis_.array() - basis_.mean();
}

desired_formation desired_formation::regular_polygon(int n, double side) {
  if (n < 2) {
    throw precondition_error("n", "a regular polygon needs n >= 2, got " + std::to_string(n));
  }
  if (!std::isfinite(side) || side <= 0.0) {
    throw precondition_error("side", "side must be a finite positive number");
  }
  // circumradius R with side = 2 R sin(π/n); n = 2 is a segment of length `side`
  const double radius = side / (2.0 * std::sin(std::numbers::pi / n));
  cvector points(n);
  for (int k = 0; k < n; ++k) {
    points(k) = std::polar(radius, std::numbers::pi - 2.0 * std::numbers::pi * k / n);
  }
  return {std::move(points), time_function::constant(1.0), time_function::constant(0.0),
          time_function::constant(0.0), time_function::constant(0.0)};
}

desired_formation desired_formation::paper_hexagon(double side) {
  if (!std::isfinite(side) || side <= 0.0) {
    throw precondition_error("side", "side must be a finite positive number");
  }
  desired_formation unit = regular_polygon(6, 1.0);
  return {unit.basis_, time_function::constant(side), time_function::constant(0.0),
          time_function::linear(0.0, 1.0), time_function::sine(0.0, 1.0, 1.0, 0.0)};
}

formation_state desired_formation::desired(double t) const {
  const time_jet s = scale_.evaluate(t);
  const time_jet theta = rotation_.evaluate(t);
  const time_jet cx = centroid_x_.evaluate(t);
  const time_jet cy = centroid_y_.evaluate(t);
  const complex c(cx.value, cy.value);
  const complex c_dot(cx.first, cy.first);
  const complex c_ddot(cx.second, cy.second);
  const complex turn = std::polar(1.0, theta.value);
  const complex i(0.0, 1.0);
  // d/dt [s e^{iθ}] = (ṡ + i s θ̇) e^{iθ};
  // d²/dt² [s e^{iθ}] = (s̈ + 2i ṡ θ̇ + i s θ̈ − s θ̇²) e^{iθ}
  const complex k0 = s.value * turn;
  const complex k1 = (s.first + i * s.value * theta.first) * turn;
  const complex k2 = (s.second + 2.0 * i * s.first * theta.first + i * s.value * theta.second -
                      s.value * theta.first * theta.first) *
                     turn;
  formation_state out;
  out.position = (k0 * centred_).array() + c;
  out.velocity = (k1 * centred_).array() + c_dot;
  out.acceleration = (k2 * centred_).array() + c_ddot;
  return out;
}

}  // namespace formation::core
