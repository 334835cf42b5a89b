#pragma once
// The pieces of the design objectives (objectives.hpp): the closed loop
// K = A·D·P, its Lyapunov solves on one complex Schur form, and a BFGS descent
// that keeps every iterate feasible.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "formation/core/interrupt.hpp"
#include "formation/core/linalg.hpp"

namespace formation::core::detail {

// K = A·D·P: column σ(k) of K is d_k·A_{:,k} (identity when pairing is empty).
[[nodiscard]] cmatrix paired_gain(const cmatrix& a, const cvector& d,
                                  const std::vector<int>& pairing);

// K = U T Uᴴ (complex Schur form, T upper triangular), computed once and
// reused by every Lyapunov solve of the same K.
struct gain_schur {
  cmatrix t;
  cmatrix u;
  double decay_rate = 0.0;  // min Re T_ii = min Re λ(K)
};
[[nodiscard]] gain_schur schur_of_gain(const cmatrix& k);

// In Schur coordinates (X̃ = Uᴴ X U, C̃ = Uᴴ C U) by Bartels–Stewart:
//   Kᴴ X + X K = C  ⇔  Tᴴ X̃ + X̃ T = C̃,
//   K Y + Y Kᴴ = W  ⇔  T Ỹ + Ỹ Tᴴ = W̃, which is the first form for the upper
//   triangular S = R Tᴴ R (R the reversal): Sᴴ (RỸR) + (RỸR) S = R W̃ R.
// Results are symmetrised (the right-hand sides are Hermitian); nullopt when
// some conj(λ_i) + λ_j = 0.
[[nodiscard]] std::optional<cmatrix> solve_schur_lyapunov(const gain_schur& s, const cmatrix& c);
[[nodiscard]] std::optional<cmatrix> solve_schur_dual_lyapunov(const gain_schur& s,
                                                               const cmatrix& w);

// The objective at one d, with its slope (objectives.hpp: objective_slope)
// and the decay rate of K. value = +∞ (slope empty) when K is not stable.
struct loop_value {
  double value = 0.0;
  cvector slope;
  double decay_rate = 0.0;
  // lq_value with the slope: the slope of decay_rate = min Re λ(K) in the
  // same convention, empty when that eigenvalue is nearly multiple.
  cvector decay_slope;
};
[[nodiscard]] loop_value lq_value(const cmatrix& a, const cvector& d,
                                  const std::vector<int>& pairing, double effort_weight,
                                  bool with_slope);
[[nodiscard]] loop_value transient_value(const cmatrix& a, const cvector& d,
                                         const std::vector<int>& pairing, double power,
                                         bool with_slope);

// The times τ of the sampled peak, in units of 1/s (objective_peak.cpp):
// τ_i = lo·2^{i/5}, i < samples, from lo = 10⁻²/max|λ(K̂)| to the first τ_i ≥ hi =
// 10²/min Re λ(K̂) of the K it is made for.
struct peak_window {
  double lo = 1e-3;
  double hi = 1e3;
  int samples = 2;
};
[[nodiscard]] peak_window window_of(const cmatrix& a, const cvector& d,
                                    const std::vector<int>& pairing);
// Φ of objective_peak.cpp on the window; +∞ also when a time scale of K̂
// leaves the window by less than a decade (fast·lo > 0.1 or slow·hi < 10).
[[nodiscard]] loop_value sampled_peak_value(const cmatrix& a, const cvector& d,
                                            const std::vector<int>& pairing,
                                            const peak_window& window, bool with_slope);

// A point of the descent: value = +∞ marks an infeasible trial.
struct evaluation {
  double value = 0.0;
  rvector gradient;  // empty when not asked for
};
// Evaluates at x, with the gradient when asked (the value is the same
// either way); may move x onto the feasible set (the rate's scaling).
using objective_function = std::function<evaluation(rvector& x, bool with_gradient)>;

struct descent_result {
  rvector x;
  double value = 0.0;
  int iterations = 0;
  std::string stopped_because;
};

// BFGS on the inverse Hessian with a backtracking (Armijo) line search: a
// trial that is infeasible or does not decrease f by 1e-4·α·gᵀp halves α.
// With `defer_gradient`, trials after the first are evaluated without the
// gradient, which the one accepted then gets by a second evaluation: worth
// it where the gradient costs as much as the value (lq), not where the value
// is most of the work (the sampled peak).
// Steps are capped at 1 in the max-norm (a factor e on every |d_j|). Stops
// when ‖g‖∞ ≤ 1e-8·max(1, |f|), when the relative decrease stays below 1e-12
// for two steps, when no step decreases f, or after max_iterations.
[[nodiscard]] descent_result minimise_bfgs(const objective_function& f, rvector x0,
                                           evaluation start, int max_iterations,
                                           const interrupt& stop, bool defer_gradient);

}  // namespace formation::core::detail
