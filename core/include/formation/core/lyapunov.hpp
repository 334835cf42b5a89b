#pragma once
// A Lyapunov certificate of stability, independent of computed eigenvalues.
#include "formation/core/linalg.hpp"

namespace formation::core {

// For M with every eigenvalue in the open right half plane (the closed loop
// ẋ = −M x), solve Mᴴ P + P M = 2I by the complex Schur form and check the
// result: if P ≻ 0 and the residual E = MᴴP + PM − 2I has ‖E‖ < 1, then
// MᴴP + PM ≻ I ≻ 0 and P proves that every eigenvalue of M has Re > 0.
// Unlike a computed spectrum this check does not degrade with clustered or
// nearly defective eigenvalues, as long as P itself is not too large for
// its own rounding (‖M‖‖P‖ n ε ≪ 1): a margin-maximising D drives the
// eigenvalues together, which is exactly when the spectrum alone is fragile.
struct lyapunov_certificate {
  bool certified = false;  // P ≻ 0 and ‖E‖_F plus its rounding bound < 1
  double residual = 0.0;   // ‖MᴴP + PM − 2I‖_F as computed
  double rounding = 0.0;   // bound on the rounding in computing it: 4 n ε ‖M‖_F ‖P‖_F
  double p_norm = 0.0;     // ‖P‖_F: how close M is to instability, scale included
};

[[nodiscard]] lyapunov_certificate certify_right_half_plane(const cmatrix& m);

}  // namespace formation::core
