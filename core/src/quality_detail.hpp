#pragma once
// The pieces of the quality report (quality.hpp), for a loop ẋ = F x.
#include <optional>

#include "formation/core/interrupt.hpp"
#include "formation/core/linalg.hpp"
#include "formation/core/quality.hpp"

namespace formation::core::detail {

// F = U T Uᴴ (complex Schur form), computed once and reused by every
// Lyapunov solve and every shift F + αI = U (T + αI) Uᴴ.
struct loop_schur {
  cmatrix f;
  cmatrix t;  // upper triangular; its diagonal is eig(F)
  cmatrix u;  // unitary
  bool real = true;
};
[[nodiscard]] loop_schur schur_of(cmatrix f);

// X with Sᴴ X + X S = R for S upper triangular, column by column
// (Bartels–Stewart): (Sᴴ + s_jj I) x_j = r_j − Σ_{k<j} s_kj x_k.
// nullopt when some conj(s_ii) + s_jj = 0.
[[nodiscard]] std::optional<cmatrix> solve_triangular_lyapunov(const cmatrix& s, const cmatrix& r);

// P with Fᴴ P + P F = −C (Hermitian, symmetrised); nullopt when F has
// eigenvalues λ_i, λ_j with conj(λ_i) + λ_j = 0.
[[nodiscard]] std::optional<cmatrix> solve_lyapunov(const loop_schur& s, const cmatrix& c);

// √(λ_max(P)/λ_min(P)) with λ_min lowered by its rounding bound; +∞ when
// P is not safely positive definite.
[[nodiscard]] double sqrt_condition(const cmatrix& p);

// Lyapunov certificate of the rate α: for G = −F − αI, solve Gᴴ P + P G = 2I
// and accept when P ≻ 0 (Cholesky) and ‖GᴴP + PG − 2I‖_F + 4nε‖G‖_F‖P‖_F < 1,
// the test of lyapunov.cpp. Then GᴴP + PG ≻ I, so d/dt xᴴPx < −2α xᴴPx along
// ẋ = Fx and ‖e^{Ft}‖₂ ≤ √cond(P)·e^{−αt}.
[[nodiscard]] std::optional<cmatrix> certify_rate(const loop_schur& s, double alpha);

struct decay_certificate {
  double rate = 0.0;        // the largest certified α found (−∞: none)
  double tail_rate = 0.0;   // α of the a-priori bound used by the peak
  double tail_bound = 0.0;  // √cond(P) at tail_rate (+∞: none)
};
// Bisection on α ∈ [0, decay_rate] to 0.1 % of decay_rate; tail at rate/2.
[[nodiscard]] decay_certificate certify_decay(const loop_schur& s, double decay_rate,
                                              const interrupt& stop);

// e^{A} by scaling and squaring of the (6, 6) Padé approximant.
[[nodiscard]] rmatrix exponential(const rmatrix& a);
[[nodiscard]] cmatrix exponential(const cmatrix& a);

// The guaranteed peak of ‖e^{Ft}‖₂ (see transient_peak), marching
// E_{k+1} = E_k e^{F h_k} with bounds of ‖e^{F(t+s)}‖ between points from
// the logarithmic norm μ₂(F) and Taylor expansions (quality_transient.cpp).
[[nodiscard]] transient_peak peak_of(const loop_schur& s, const decay_certificate& c,
                                     const interrupt& stop);

// min_ω σ_min(iωI − F) by level sets of the Hamiltonian [[F, γI], [−γI, −Fᴴ]]
// (it has an eigenvalue iω iff γ is a singular value of iωI − F), to
// relative `tolerance`. `decay_rate` is −max Re λ(F) > 0.
[[nodiscard]] double stability_radius(const loop_schur& s, double decay_rate, double tolerance,
                                      const interrupt& stop);

// ‖m‖₂.
[[nodiscard]] double spectral_norm(const cmatrix& m);

}  // namespace formation::core::detail
