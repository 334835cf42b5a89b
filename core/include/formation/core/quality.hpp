#pragma once
// How good a diagonal stabilizer is, beyond stable or not (docs/stabilizers.md):
// the figures a control engineer asks of a loop ẋ = F x.
//   single integrator: ė = −K e, K = Φ⁻¹D, so F = −K (n×n);
//   double integrator: ë = −K₁e − K₂ė, K_i = Φ⁻¹D_i, so F = M = [[0, I], [−K₁, −K₂]] (2n×2n).
#include <optional>
#include <string>
#include <vector>

#include "formation/core/interrupt.hpp"
#include "formation/core/linalg.hpp"

namespace formation::core {

// max_{t ≥ 0} ‖e^{Ft}‖₂, the worst amplification of an initial error.
struct transient_peak {
  double lower = 1.0;  // ‖e^{F·time}‖₂, a value attained (≥ 1: t = 0 gives 1)
  double upper = 1.0;  // guaranteed ‖e^{Ft}‖₂ ≤ upper for every t ≥ 0; upper ≤ 1.01·lower
  double time = 0.0;  // where `lower` is attained
  // A Lyapunov a-priori bound: ‖e^{Ft}‖₂ ≤ bound·e^{−bound_rate·t} for all t ≥ 0,
  // bound = √cond(P) for P certifying the rate bound_rate (half the certified rate).
  double bound = 1.0;
  double bound_rate = 0.0;
};

struct quality_options {
  double effort_weight = 1.0;  // r > 0 of the LQ cost ∫‖e‖² + r‖u‖² dt
  interrupt stop;              // asked between the expensive steps
};

// Every figure is of the loop as given. When it is not stable (decay_rate at
// or below the rounding threshold of its eigenvalues) the report still says
// what means something: decay_rate (≤ 0), gain_norm, gain_spread; the rest
// is certified_decay_rate = −∞, peak.upper = peak.bound = +∞ (lower 1 at t = 0),
// lq_cost = lq_ratio = +∞, stability radii 0, margins nullopt with the reason.
struct quality_report {
  double decay_rate = 0.0;  // single: min Re λ(K); double: −max Re λ(M)
  // The largest α (bisection to 0.1 % of decay_rate) for which a Lyapunov
  // certificate proves every Re λ(−F) > α, rounding accounted as in
  // lyapunov.cpp; ≤ decay_rate. −∞ when not even α = 0 is certified.
  double certified_decay_rate = 0.0;
  transient_peak peak;
  // J = Σ_i ∫‖e‖² + r‖u‖² dt over the unit initial errors e₀ = e_i (double: ė₀ = 0),
  // the unstructured LQ optimum of the same problem, and their ratio ≥ 1.
  double lq_cost = 0.0, lq_optimum = 0.0, lq_ratio = 0.0;
  // Complex distance to instability min_ω σ_min(iωI − F), to relative 1e-4
  // (the true value lies in [stability_radius·(1 − 1e-4), stability_radius]),
  // and the same divided by ‖F‖₂.
  double stability_radius = 0.0, relative_stability_radius = 0.0;
  // Largest common input delay τ keeping the loop stable.
  std::optional<double> delay_margin;
  std::string delay_margin_reason;  // set when delay_margin is nullopt
  // Largest zero-order-hold sampling period h keeping the sampled loop stable.
  std::optional<double> sampling_limit;
  std::string sampling_limit_reason;  // set when sampling_limit is nullopt
  double gain_norm = 0.0;             // ‖K‖₂ (double: ‖[K₁ K₂]‖₂)
  double gain_spread = 0.0;  // max|d_i| / min|d_i| (double: of d₁); +∞ when some d_i = 0
};

// Single integrator ė = −Φ⁻¹D e. `inverse` is Φ⁻¹ (square, n ≥ 2, finite),
// `d` the diagonal of D (n finite entries), effort_weight finite and > 0;
// otherwise precondition_error.
[[nodiscard]] quality_report assess_single(const cmatrix& inverse, const cvector& d,
                                           const quality_options& options = {});

// Double integrator ë = −Φ⁻¹D₁ e − Φ⁻¹D₂ ė. The delay margin and the sampling
// limit are computed when D₂ = γD₁ with γ real (otherwise nullopt and why).
[[nodiscard]] quality_report assess_double(const cmatrix& inverse, const cvector& d1,
                                           const cvector& d2, const quality_options& options = {});

// ‖e^{Ft}‖₂ on the grid t_k = k·horizon/(points − 1), k = 0 … points − 1:
// the curve whose maximum transient_peak brackets, for a plot. Each value is
// a lower bound within 1e-6 relative of the true norm (subspace iteration
// with a bracket, as the peak's), on E_k = (e^{Fh})^k with one matrix
// exponential for the whole grid.
struct transient_curve {
  std::vector<double> times;
  std::vector<double> norms;
};
// Single integrator: F = −K, K the z-domain gain (n×n, finite).
[[nodiscard]] transient_curve single_transient_curve(const cmatrix& gain, double horizon,
                                                     int points, const interrupt& stop = {});
// Double integrator: F = [[0, I], [−K₁, −K₂]], K₁, K₂ the z-domain position
// and velocity gains (n×n each, finite).
[[nodiscard]] transient_curve double_transient_curve(const cmatrix& position_gain,
                                                     const cmatrix& velocity_gain, double horizon,
                                                     int points, const interrupt& stop = {});
// The grid's size a curve accepts: 2 … max_transient_points.
inline constexpr int max_transient_points = 100'000;

}  // namespace formation::core
