// The quality report of a diagonal stabilizer (docs/stabilizers.md).
#include "formation/core/quality.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "formation/core/error.hpp"
#include "formation/core/spectrum.hpp"
#include "formation/core/verification.hpp"
#include "quality_detail.hpp"

namespace formation::core {
namespace {

constexpr double infinity = std::numeric_limits<double>::infinity();
constexpr double radius_tolerance = 1e-4;
const char* const unstable_reason = "the loop is not stable";

void require_options(const quality_options& options) {
  if (!std::isfinite(options.effort_weight) || !(options.effort_weight > 0.0)) {
    throw precondition_error("effort_weight", "effort_weight must be finite and > 0");
  }
}

double spread(const cvector& d) {
  const double smallest = d.cwiseAbs().minCoeff();
  return smallest == 0.0 ? infinity : d.cwiseAbs().maxCoeff() / smallest;
}

// Single integrator ė = −K e(t − τ): det(sI + e^{−sτ}K) = Π_j (s + λ_j e^{−sτ})
// (triangularise K), so per eigenvalue λ = |λ|e^{iθ} the roots reach s = ±i|λ|
// first at τ = (π/2 − |θ|)/|λ|. The product holds for any K, diagonalizable
// or not; a Jordan block changes only the behaviour at τ exactly equal to it.
double single_delay_margin(const cvector& lambda) {
  double tau = infinity;
  for (const complex& l : lambda) {
    tau = std::min(tau, (0.5 * std::numbers::pi - std::abs(std::arg(l))) / std::abs(l));
  }
  return tau;
}

// Single integrator sampled with period h: e_{k+1} = (I − hK)e_k, stable iff
// every |1 − hλ| < 1, i.e. h < 2 Re λ / |λ|².
double single_sampling_limit(const cvector& lambda) {
  double h = infinity;
  for (const complex& l : lambda) h = std::min(h, 2.0 * l.real() / std::norm(l));
  return h;
}

// Double integrator, D₂ = γD₁, per mode σ of K₁: s² + σ(1 + γs)e^{−sτ} = 0.
// On s = iω: ω⁴ = |σ|²(1 + γ²ω²), so ω² = (|σ|²γ² + √(|σ|⁴γ⁴ + 4|σ|²))/2, and
// e^{−iωτ} = ω²/(σ(1 + iγω)) gives the smallest τ ≥ 0 for ω and −ω.
double double_delay_margin(const cvector& sigma, double gamma) {
  double tau = infinity;
  for (const complex& s : sigma) {
    const double a = std::norm(s);
    const double w2 =
        0.5 * (a * gamma * gamma + std::sqrt(a * a * gamma * gamma * gamma * gamma + 4.0 * a));
    const double omega = std::sqrt(w2);
    for (const double w : {omega, -omega}) {
      // −wτ ≡ φ (mod 2π) with φ = arg(w²/(σ(1 + iγw))).
      const double phi = std::arg(w2 / (s * complex(1.0, gamma * w)));
      // w > 0: τ = (−φ − 2πk)/ω; w < 0: τ = (φ + 2πk)/ω.
      double turn = std::fmod(w > 0.0 ? -phi : phi, 2.0 * std::numbers::pi);
      if (turn < 0.0) turn += 2.0 * std::numbers::pi;
      tau = std::min(tau, turn / omega);
    }
  }
  return tau;
}

// Spectral radius of the zero-order-hold step of ë = u, u = −σe − γσė:
// [[1 − h²σ/2, h − h²γσ/2], [−hσ, 1 − hγσ]], whose characteristic
// polynomial is z² − (2 − hγσ − h²σ/2) z + (1 − hγσ + h²σ/2).
double zoh_radius(complex sigma, double gamma, double h) {
  const complex b = -(2.0 - h * gamma * sigma - 0.5 * h * h * sigma);
  const complex c = 1.0 - h * gamma * sigma + 0.5 * h * h * sigma;
  const complex root = std::sqrt(b * b - 4.0 * c);
  return std::max(std::abs(0.5 * (-b + root)), std::abs(0.5 * (-b - root)));
}

// The first h at which some mode's ZOH step reaches spectral radius 1: a
// geometric scan with ratio 1.01 from 10⁻³ of the mode's time scale
// 1/(|γσ| + √|σ|) (where the step is a contraction: it is e^{hS} up to
// O(h²)) to 10³ of it, then 60 bisections of the first bracket. The scan
// sees every crossing into instability but one whose unstable excursion is
// narrower than 1 % in h.
double double_sampling_limit(const cvector& sigma, double gamma) {
  double limit = infinity;
  for (const complex& s : sigma) {
    const double scale = 1.0 / (std::abs(gamma * s) + std::sqrt(std::abs(s)));
    double lo = 1e-3 * scale;
    double hi = lo;
    while (zoh_radius(s, gamma, lo) >= 1.0 && lo > 1e-12 * scale) lo *= 0.5;
    for (hi = lo * 1.01; hi < std::min(1e3 * scale, limit); hi *= 1.01) {
      if (zoh_radius(s, gamma, hi) >= 1.0) break;
      lo = hi;
    }
    if (hi >= std::min(1e3 * scale, limit)) continue;
    for (int i = 0; i < 60; ++i) {
      const double mid = 0.5 * (lo + hi);
      (zoh_radius(s, gamma, mid) < 1.0 ? lo : hi) = mid;
    }
    limit = std::min(limit, lo);
  }
  return limit;
}

// The figures that need only the loop matrix F and its weights: decay
// certificate, peak, LQ cost ∫xᴴ(C)x over the initial states (trace over the
// first `cost_rows` coordinates), stability radius.
void assess_loop(const detail::loop_schur& s, const cmatrix& cost, Eigen::Index cost_rows,
                 const quality_options& options, quality_report& out) {
  const auto& stop = options.stop;
  stop.check("the quality report");
  const detail::decay_certificate certificate = detail::certify_decay(s, out.decay_rate, stop);
  out.certified_decay_rate = certificate.rate;
  stop.check("the quality report");
  out.peak = detail::peak_of(s, certificate, stop);
  stop.check("the quality report");
  // Fᴴ P + P F = −C: P = ∫ e^{Fᴴt} C e^{Ft} dt, so x₀ᴴ P x₀ is the cost from x₀.
  if (const auto p = detail::solve_lyapunov(s, cost)) {
    out.lq_cost = p->diagonal().head(cost_rows).real().sum();
  } else {
    out.lq_cost = infinity;
  }
  out.lq_ratio = out.lq_cost / out.lq_optimum;
  stop.check("the quality report");
  out.stability_radius = detail::stability_radius(s, out.decay_rate, radius_tolerance, stop);
  out.relative_stability_radius = out.stability_radius / detail::spectral_norm(s.f);
}

void mark_unstable(quality_report& out) {
  out.certified_decay_rate = -infinity;
  out.peak = transient_peak{1.0, infinity, 0.0, infinity, 0.0};
  out.lq_cost = out.lq_ratio = infinity;
  out.stability_radius = out.relative_stability_radius = 0.0;
  out.delay_margin_reason = out.sampling_limit_reason = unstable_reason;
}

}  // namespace

quality_report assess_single(const cmatrix& inverse, const cvector& d,
                             const quality_options& options) {
  require_diagonal(inverse, d, "d");
  require_options(options);
  const Eigen::Index n = inverse.rows();
  const double r = options.effort_weight;
  quality_report out;
  const cmatrix k = inverse * d.asDiagonal();
  out.gain_norm = detail::spectral_norm(k);
  out.gain_spread = spread(d);
  out.lq_optimum = static_cast<double>(n) * std::sqrt(r);  // scalar LQR: P = √r per axis
  options.stop.check("the quality report");
  const detail::loop_schur s = detail::schur_of(-k);
  // eig(K) from the scaled solve (spectrum.hpp): the Schur form of K
  // itself, which the loop's figures need, reads the slow eigenvalues of a
  // D spanning decades less accurately (docs/stabilizers.md §9).
  const cvector lambda = eigenvalues_of_scaled_columns(inverse, d);
  out.decay_rate = lambda.real().minCoeff();
  if (!(out.decay_rate > stability_threshold(lambda))) {
    mark_unstable(out);
    return out;
  }
  const cmatrix cost = cmatrix::Identity(n, n) + r * (k.adjoint() * k);
  assess_loop(s, cost, n, options, out);
  out.delay_margin = single_delay_margin(lambda);
  out.sampling_limit = single_sampling_limit(lambda);
  return out;
}

quality_report assess_double(const cmatrix& inverse, const cvector& d1, const cvector& d2,
                             const quality_options& options) {
  require_diagonal(inverse, d1, "d1");
  require_diagonal(inverse, d2, "d2");
  require_options(options);
  const Eigen::Index n = inverse.rows();
  const double r = options.effort_weight;
  quality_report out;
  cmatrix gains(n, 2 * n);  // [K₁ K₂]
  gains << inverse * d1.asDiagonal(), inverse * d2.asDiagonal();
  out.gain_norm = detail::spectral_norm(gains);
  out.gain_spread = spread(d1);
  // Scalar LQR of ë = u with cost e² + r u²: P₁₁ = √2 r^{1/4} per axis.
  out.lq_optimum = std::numbers::sqrt2 * static_cast<double>(n) * std::pow(r, 0.25);
  options.stop.check("the quality report");
  cmatrix m = cmatrix::Zero(2 * n, 2 * n);
  m.topRightCorner(n, n).setIdentity();
  m.bottomRows(n) = -gains;
  const detail::loop_schur s = detail::schur_of(m);
  const cvector lambda = s.t.diagonal();
  out.decay_rate = -lambda.real().maxCoeff();
  if (!(out.decay_rate > stability_threshold(lambda))) {
    mark_unstable(out);
    return out;
  }
  cmatrix cost = r * (gains.adjoint() * gains);
  cost.topLeftCorner(n, n) += cmatrix::Identity(n, n);
  assess_loop(s, cost, n, options, out);
  const auto gamma = proportionality(d1, d2);
  if (!gamma || !(*gamma > 0.0)) {
    out.delay_margin_reason = out.sampling_limit_reason =
        "computed only for D2 = gamma D1 with a real gamma > 0";
    return out;
  }
  options.stop.check("the quality report");
  const cvector sigma = eigenvalues_of_scaled_columns(inverse, d1);
  out.delay_margin = double_delay_margin(sigma, *gamma);
  out.sampling_limit = double_sampling_limit(sigma, *gamma);
  if (!std::isfinite(*out.sampling_limit)) {
    out.sampling_limit.reset();
    out.sampling_limit_reason = "no sampling period up to 1000 time scales destabilises the loop";
  }
  return out;
}

}  // namespace formation::core
