#pragma once
// Independent checks of a diagonal stabilizer, from scratch (docs/mathematics.md §2–3).
#include <optional>
#include <vector>

#include "formation/core/interrupt.hpp"
#include "formation/core/linalg.hpp"
#include "formation/core/lyapunov.hpp"

namespace formation::core {

struct single_verification {
  bool stable = false;              // every Re λ(DΦ⁻¹) > stability_threshold
  cvector eigenvalues;              // eig(D Φ⁻¹) = eig(K_ξ)
  double min_real_part = 0.0;       // min Re λ: the convergence rate
  double eigenvalue_ratio = 0.0;    // ρ = min Re λ / max |λ|
  cvector closed_loop_eigenvalues;  // eig(−Φ⁻¹ D) = eig(−K_z), from a solve of its own
  // Stability proved without eigenvalues: P ≻ 0 with (DΦ⁻¹)ᴴP + P DΦ⁻¹ ≈ 2I.
  lyapunov_certificate certificate;
};

// Single integrator ż_e = −Φ⁻¹D z_e. `inverse` is Φ⁻¹, `d` the diagonal of D.
// `stop` is asked between the eigen-solves and the certificate.
[[nodiscard]] single_verification verify_single(const cmatrix& inverse, const cvector& d,
                                                const interrupt& stop = {});
// With a pairing σ (pairing.hpp; empty for the identity), ż_e = −A·D·P z_e: eigenvalues =
// eig(D·PA), closed_loop_eigenvalues = eig(−A·D·P), the certificate for D·PA.
[[nodiscard]] single_verification verify_single(const cmatrix& inverse, const cvector& d,
                                                const std::vector<int>& pairing,
                                                const interrupt& stop = {});

// eig(D·PA) with A = Φ⁻¹ and P the permutation of the pairing σ (empty for
// the identity): the spectrum verify_single reports and a double
// integrator's σ, from the scaled solve of spectrum.hpp.
[[nodiscard]] cvector paired_eigenvalues(const cmatrix& inverse, const cvector& d,
                                         const std::vector<int>& pairing);

struct double_verification {
  bool stable = false;              // every closed-loop eigenvalue has Re < 0
  cvector eigenvalues;              // σ = eig(D₁Φ⁻¹)
  double min_real_part = 0.0;       // min Re σ
  cvector closed_loop_eigenvalues;  // the 2n eigenvalues of [[0, I], [−Φ⁻¹D₁, −Φ⁻¹D₂]]
  double decay_rate = 0.0;          // −max Re of the closed-loop eigenvalues
  lyapunov_certificate certificate;  // for −(closed-loop matrix), without eigenvalues
  // When D₂ = γD₁ for a real γ: γ and γ_min (docs/mathematics.md §3).
  std::optional<double> gamma;
  std::optional<double> gamma_min;
};

// Throws precondition_error(field) unless inverse is square and finite and d
// holds inverse.rows() finite entries.
void require_diagonal(const cmatrix& inverse, const cvector& d, const char* field);

// γ with D₂ = γD₁ when such a real γ exists (entries agree to 1e-12 relative).
[[nodiscard]] std::optional<double> proportionality(const cvector& d1, const cvector& d2);

// Double integrator z̈_e = −Φ⁻¹D₁ z_e − Φ⁻¹D₂ ż_e.
[[nodiscard]] double_verification verify_double(const cmatrix& inverse, const cvector& d1,
                                                const cvector& d2, const interrupt& stop = {});
// With a pairing σ: K₁ = A·D₁·P, K₂ = A·D₂·P, eigenvalues σ = eig(D₁·PA)
// (the γ_min rule applies to them).
[[nodiscard]] double_verification verify_double(const cmatrix& inverse, const cvector& d1,
                                                const cvector& d2, const std::vector<int>& pairing,
                                                const interrupt& stop = {});

}  // namespace formation::core
