#pragma once
// Desired formations z_d(t) = c(t) + s(t) e^{iθ(t)} (p_i − p̄) (docs/mathematics.md §5).
#include "formation/core/linalg.hpp"
#include "formation/core/time_function.hpp"

namespace formation::core {

// z_d, ż_d and z̈_d at one time, exact (no finite differences).
struct formation_state {
  cvector position;
  cvector velocity;
  cvector acceleration;
};

class desired_formation {
 public:
  // Basis points p_i (n ≥ 2, finite); scale s(t), rotation θ(t) in radians,
  // centroid c(t) = x(t) + i y(t).
  desired_formation(cvector basis_points, time_function scale, time_function rotation,
                    time_function centroid_x, time_function centroid_y);

  // Regular n-gon of the given side, vertices from the left going clockwise
  // (for n = 6 the paper's basis order), centred at 0; s = 1, θ = 0, c = 0.
  static desired_formation regular_polygon(int n, double side);
  // The paper's example: unit-side hexagon basis, s(t) = side, c(t) = t + i sin t.
  static desired_formation paper_hexagon(double side = 2.0);

  [[nodiscard]] int size() const noexcept { return static_cast<int>(basis_.size()); }
  [[nodiscard]] const cvector& basis_points() const noexcept { return basis_; }
  [[nodiscard]] const time_function& scale() const noexcept { return scale_; }
  [[nodiscard]] const time_function& rotation() const noexcept { return rotation_; }
  [[nodiscard]] const time_function& centroid_x() const noexcept { return centroid_x_; }
  [[nodiscard]] const time_function& centroid_y() const noexcept { return centroid_y_; }

  [[nodiscard]] formation_state desired(double t) const;

 private:
  cvector basis_;
  cvector centred_;  // p_i − p̄
  time_function scale_;
  time_function rotation_;
  time_function centroid_x_;
  time_function centroid_y_;
};

}  // namespace formation::core
