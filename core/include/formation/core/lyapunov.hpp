#pragma once
// A Lyapunov certificate of stability, independent of computed eigenvalues.
#include <optional>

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
  // The shift c of the definiteness proof: P ≻ 0 is proved by a Cholesky
  // factorisation of P − cI that succeeds in floating point.
  double definiteness_shift = 0.0;
};

// Rump's criterion (BIT 46, 2006): if the floating-point Cholesky
// factorisation of P − cI succeeds, with c = γ/(1 − 2γ)·tr P and
// γ = k·u/(1 − k·u) (u = ε/2, k = 2n + 4 for complex arithmetic, twice the
// real n + 1 and two more), then the exact Hermitian P is positive
// definite. A plain Cholesky success proves only that some P + ΔP is, with
// ‖ΔP‖ of order n·u·tr P, which is not enough once λ_min(P) is that small.
// Returns the shift used, or nullopt when the factorisation fails.
[[nodiscard]] std::optional<double> prove_positive_definite(const cmatrix& p);

[[nodiscard]] lyapunov_certificate certify_right_half_plane(const cmatrix& m);

}  // namespace formation::core
