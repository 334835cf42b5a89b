#pragma once
// Design objectives for a diagonal stabilizer (docs/stabilizers.md): given a
// stabilizing d₀, improve d by local optimisation of a smooth cost of the
// closed loop.
//
// The loop is ė = −K e in the z domain, K = A·D·P with A = Φ⁻¹, D = diag(d)
// and P the pairing: coordinate k is driven by agent σ(k), (D P)_{k,j} =
// d_k·[σ(k) = j], so column σ(k) of K is d_k·A_{:,k}. An empty pairing is the
// identity (K = A·D). eig(A·D) = eig(D·A), the spectrum stabilize_single
// makes stable.
#include <optional>
#include <string>
#include <vector>

#include "formation/core/interrupt.hpp"
#include "formation/core/linalg.hpp"

namespace formation::core {

// What minimise_transient minimises (both are scale-free: unchanged by d → c·d).
enum class transient_measure {
  sampled_peak,    // sampled_peak below: a smooth maximum of ‖e^{−Kt}‖ over time
  lyapunov_bound,  // transient_surrogate below: the bound e^{f_p/2} ≥ √cond(P)
};

struct objective_options {
  // r > 0 of the LQ cost ∫‖e‖² + r‖u‖² dt, u = −K e (minimise_lq only).
  double effort_weight = 1.0;
  // When set (> 0), every returned d has decay_rate(K) = min Re λ(K) ≥ rate.
  std::optional<double> rate;
  // minimise_transient only: the measure, and p ≥ 1 of f_p for lyapunov_bound.
  transient_measure measure = transient_measure::sampled_peak;
  double transient_power = 8.0;
  int max_iterations = 200;  // BFGS steps at most (≥ 0), per descent
  // minimise_lq only: descend from the chain start too, and keep the lower J.
  bool chain_start = true;
  interrupt stop;  // asked every iteration; throws core::interrupted
};

// minimise_lq's second descent, from the chain start (see there).
struct chain_descent {
  double objective_scaled = 0.0;  // J at the best scaling of the chain start
  double objective = 0.0;         // J where its descent stopped
  int iterations = 0;
  std::string stopped_because;
  bool chosen = false;  // its d is the result (its J is below the first descent's)
};

struct optimised_gain {
  cvector d;                     // the improved diagonal
  double objective_start = 0.0;  // the objective at d₀ as given
  // minimise_lq: min over admissible c > 0 of J(c·d₀) (c ≥ rate/decay_rate(K₀)
  // with a rate), the point the descent starts from. minimise_transient: f(d₀).
  double objective_scaled = 0.0;
  double objective = 0.0;  // the objective at d (≤ objective_scaled)
  // Of the descent from d₀ (chain: of the other one).
  int iterations = 0;  // accepted BFGS steps
  std::string stopped_because;
  // minimise_lq: the descent from the chain start, when there is one.
  std::optional<chain_descent> chain;
};

// J(d) = tr P, Kᴴ P + P K = I + r·KᴴK: the LQ cost ∫₀^∞ ‖e‖² + r‖K e‖² dt summed
// over the n unit initial errors e₀ = e_i. Unstructured optimum n√r at
// K = I/√r. +∞ when K is not stable (or P is not numerically positive
// definite). Preconditions: see minimise_lq.
[[nodiscard]] double lq_cost(const cmatrix& inverse, const cvector& d,
                             const std::vector<int>& pairing = {}, double effort_weight = 1.0);

// f_p(d) = (log tr P^p + log tr P^{−p})/p, Kᴴ P + P K = 2I, p ≥ 1: a smooth,
// scale-free (f_p(c·d) = f_p(d) for c > 0) surrogate of the transient peak,
// since max_t ‖e^{−Kt}‖₂ ≤ √cond(P) ≤ e^{f_p/2}, and f_p decreases to
// log cond(P) as p grows (p = 1: log tr P + log tr P⁻¹). +∞ when not stable.
[[nodiscard]] double transient_surrogate(const cmatrix& inverse, const cvector& d,
                                         const std::vector<int>& pairing = {}, double power = 8.0);

// Φ(d) ≈ log max_t ‖e^{−Kt}‖₂, smooth and scale-free: with K̂ = K/s,
// s = Re tr K / n, the soft maximum (1/16)·log Σ_i e^{16 ℓ_i} of
// ℓ_i = log (tr (E_iᴴE_i)⁴)/8 ≥ log ‖E_i‖₂, E_i = e^{−K̂τ_i}, over a geometric
// grid of N times τ_i = lo·2^{i/5} (five per doubling, 16.6 per decade) from
// lo = 10⁻²/max|λ(K̂)| to the first τ_i ≥ 10²/min Re λ(K̂)
// (minimise_transient keeps the grid of d₀ and treats d whose time scales
// come within a decade of its ends as outside the domain). e^{Φ}
// overestimates the sampled peak by at most a factor n^{1/8}·N^{1/16}.
// +∞ when K is not stable.
// The Lyapunov bound of transient_surrogate is a poor guide to the peak
// itself (its minimiser can have a higher peak than the start; see the
// tests), so minimise_transient uses Φ unless told otherwise.
// `grid_of`: the d whose grid is used (d itself when empty); fixed, Φ is smooth.
[[nodiscard]] double sampled_peak(const cmatrix& inverse, const cvector& d,
                                  const std::vector<int>& pairing = {},
                                  const cvector& grid_of = {});

// A value with its derivative in d: for every direction δd,
// value(d + δd) = value(d) + 2 Re Σ_j slope_j δd_j + O(‖δd‖²).
// value = +∞ and slope empty when K is not stable.
struct objective_slope {
  double value = 0.0;
  cvector slope;
};
[[nodiscard]] objective_slope lq_cost_slope(const cmatrix& inverse, const cvector& d,
                                            const std::vector<int>& pairing = {},
                                            double effort_weight = 1.0);
[[nodiscard]] objective_slope sampled_peak_slope(const cmatrix& inverse, const cvector& d,
                                                 const std::vector<int>& pairing = {},
                                                 const cvector& grid_of = {});
[[nodiscard]] objective_slope transient_surrogate_slope(const cmatrix& inverse, const cvector& d,
                                                        const std::vector<int>& pairing = {},
                                                        double power = 8.0);

// The best scaling of d for the LQ cost. J(c·d) = a/c + r·b·c with
// a = tr X (Kᴴ X + X K = I) and b = tr Y (Kᴴ Y + Y K = KᴴK), so
// c* = √(a/(r b)) and J(c*·d) = 2√(r a b). With a rate, c is at least
// rate/decay_rate(K) (J is convex in c, so the constrained optimum is the
// larger of the two). {1, +∞} when K is not stable.
struct scaling {
  double c = 1.0;
  double cost = 0.0;
};
[[nodiscard]] scaling best_scaling(const cmatrix& inverse, const cvector& d,
                                   const std::vector<int>& pairing = {}, double effort_weight = 1.0,
                                   std::optional<double> rate = std::nullopt);

// Minimises J(d) (lq_cost) by BFGS over u_j = log|d_j| (the signs of a real d
// kept when A and d₀ are real) and, when A or d₀ is complex, the phases
// φ_j = arg d_j too, from the best scaling of d₀. The line search rejects every
// trial that is not stable (Lyapunov solve failed, P not positive definite or
// min Re λ(K) ≤ 0) and halves the step. With a rate, a trial with
// decay_rate(K) < rate is scaled up by rate/decay_rate(K) (scaling up keeps
// it stable and meets the rate) and accepted only if J still decreased
// enough, so every iterate is feasible.
//
// With options.chain_start, a second descent starts from the chain start: the
// construction along the nested ordering of P·A with the largest steps that
// keep each leading block stable, so that the gains fall along the chain
// (docs/stabilizers.md, "lq"). J has several local minima over diagonal D,
// and the margin construction's alternating gains often sit in a poor one
// (Jacobi n = 20: J = 7,479 from it, 4,886 from the chain start). The
// lower of the two results is returned. The result never costs more than the
// start (objective ≤ objective_scaled ≤ objective_start, the last when d₀
// meets the rate).
//
// Preconditions (precondition_error): inverse square, n ≥ 2, finite; d₀ of
// size n, finite, stabilizing; pairing empty or a permutation of 0..n−1;
// effort_weight finite and > 0; rate, when set, finite and > 0;
// max_iterations ≥ 0.
[[nodiscard]] optimised_gain minimise_lq(const cmatrix& inverse, const cvector& d0,
                                         const std::vector<int>& pairing = {},
                                         const objective_options& options = {});

// Minimises the transient measure (options.measure) by the same descent, from d₀, then
// scales the result (f is unchanged) so that decay_rate(K) equals the rate
// when one is given, and the start's decay_rate(K₀) otherwise. Same
// preconditions as minimise_lq, and transient_power finite and ≥ 1
// (effort_weight is not used). Cost of one evaluation of sampled_peak:
// five n×n matrix exponentials and about five products per sample, and
// with its slope two more products per sample and five 2n×2n exponentials;
// in real arithmetic when K is.
[[nodiscard]] optimised_gain minimise_transient(const cmatrix& inverse, const cvector& d0,
                                                const std::vector<int>& pairing = {},
                                                const objective_options& options = {});

}  // namespace formation::core
