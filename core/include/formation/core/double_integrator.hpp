#pragma once
// Double-integrator stabilizers D₁, D₂ = γD₁ (docs/mathematics.md §2–3).
#include <optional>
#include <vector>

#include "formation/core/stabilizer.hpp"

namespace formation::core {

// γ_min = max_i |Im σ_i| / (|σ_i| √Re σ_i) for the eigenvalues σ of D₁Φ⁻¹;
// the closed loop is stable iff every Re σ > 0 and γ > γ_min. Infinity when
// some Re σ ≤ 0 (no γ helps).
[[nodiscard]] double gamma_min(const cvector& sigma);

// λ² + a λ + b is Hurwitz (both roots Re < 0): with a = a₁+ib₁, b = a₂+ib₂,
// iff a₁ > 0 and a₁²a₂ + a₁b₁b₂ − b₂² > 0.
[[nodiscard]] bool quadratic_is_hurwitz(complex a, complex b);

// [[0, I], [−Φ⁻¹D₁, −Φ⁻¹D₂]], the 2n×2n closed loop in z.
[[nodiscard]] cmatrix double_integrator_closed_loop(const cmatrix& inverse, const cvector& d1,
                                                    const cvector& d2);
// [[0, I], [−A·D₁·P, −A·D₂·P]] for a pairing σ (pairing.hpp).
[[nodiscard]] cmatrix double_integrator_closed_loop(const cmatrix& inverse, const cvector& d1,
                                                    const cvector& d2,
                                                    const std::vector<int>& pairing);

struct double_options {
  stabilizer_options single;  // how D₁ is found
  // At or below γ_min of the D₁ found, D₁ is scaled up by (2γ_min/γ)² so that
  // γ is twice the bound; with single.rate fixed it is refused instead (a
  // value, not an exception).
  std::optional<double> gamma;
};

// d1.pairing is the pairing σ of both gains: K₁ = Φ⁻¹D₁P, K₂ = Φ⁻¹D₂P.
struct double_stabilizer {
  single_stabilizer d1;
  double gamma = 0.0;
  double gamma_min = 0.0;
  cvector d2;                    // γ D₁
  double_verification verified;  // recomputed from d1 and d2 alone
};

// Default γ when the caller gives none: 2·max(γ_min, 1/√min|σ|), i.e. at
// least twice the bound and at least critically damped for the slowest mode.
[[nodiscard]] double default_gamma(const cvector& sigma);

[[nodiscard]] stabilization<double_stabilizer> stabilize_double(const cmatrix& inverse,
                                                                const double_options& options = {});
[[nodiscard]] stabilization<double_stabilizer> stabilize_double(const transform& t,
                                                                const double_options& options = {});

}  // namespace formation::core
