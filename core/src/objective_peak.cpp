// The sampled transient peak of K = A·D·P and its slope in d
// (docs/stabilizers.md): a smooth, scale-free stand-in for max_t ‖e^{−Kt}‖₂.
#include <cmath>
#include <limits>

#include "objectives_detail.hpp"
#include "quality_detail.hpp"

namespace formation::core::detail {
namespace {

constexpr double infinity = std::numeric_limits<double>::infinity();
constexpr int schatten_half = 4;   // m: ‖E‖₂ ≤ (tr (EᴴE)^m)^{1/2m} ≤ n^{1/2m}‖E‖₂
constexpr double softness = 16.0;  // p of the soft maximum over the samples

// (EᴴE)^{m−1}
cmatrix gram_power(const cmatrix& gram, int power) {
  cmatrix out = cmatrix::Identity(gram.rows(), gram.cols());
  for (int k = 0; k < power; ++k) out = (out * gram).eval();
  return out;
}

}  // namespace

// With K̂ = K/s, s = Re tr K / n (s > 0 for a stable K, so K̂ is unchanged by
// K → cK), E_i = e^{−K̂τ_i} on the geometric grid of the window, N_i = tr (E_iᴴE_i)^m,
// ℓ_i = log N_i / 2m ≥ log ‖E_i‖₂:
//   Φ = (1/p) log Σ_i e^{p ℓ_i}   (≥ max_i ℓ_i, within log N / p of it).
// Slope: dℓ_i = Re tr(G_i dE_i)/N_i with G_i = (E_iᴴE_i)^{m−1}E_iᴴ, and
// tr(G dE) = −tr(X dK̂) for X = ∫₀^τ e^{−K̂σ} G e^{−K̂(τ−σ)} dσ, the upper-right
// block of exp([[−K̂τ, Gτ], [0, −K̂τ]]) (Van Loan). Then
// dΦ = Re tr(B̂ dK̂), B̂ = −Σ_i ω_i X_i / N_i (ω the soft-max weights), and
// dK̂ = dK/s − K̂ Re tr(dK)/(n s) gives dΦ = Re tr((B̂/s − γ I) dK),
// γ = Re tr(B̂ K̂)/(n s).
peak_window window_of(const cmatrix& a, const cvector& d, const std::vector<int>& pairing) {
  const cmatrix k = paired_gain(a, d, pairing);
  const gain_schur schur = schur_of_gain(k);
  const double s = k.trace().real() / static_cast<double>(a.rows());
  peak_window w;
  // An unstable d has no time scales: the default window, on which its
  // measure is +∞ all the same (sampled_peak_value).
  if (!(s > 0.0) || !(schur.decay_rate > 0.0)) return w;
  const double fast = schur.t.diagonal().cwiseAbs().maxCoeff() / s;
  const double slow = schur.decay_rate / s;
  w.lo = 1e-2 / fast;
  w.hi = 1e2 / slow;
  w.samples = 2 + static_cast<int>(std::ceil(16.0 * std::log10(w.hi / w.lo)));
  return w;
}

loop_value sampled_peak_value(const cmatrix& a, const cvector& d, const std::vector<int>& pairing,
                              const peak_window& window, bool with_slope) {
  const cmatrix k = paired_gain(a, d, pairing);
  const gain_schur schur = schur_of_gain(k);
  const double n = static_cast<double>(a.rows());
  const double s = k.trace().real() / n;
  if (!(schur.decay_rate > 0.0) || !(s > 0.0))
    return {infinity, cvector(), schur.decay_rate, cvector()};
  // Outside the window's reach (time scales of K̂ within a decade of its ends)
  // the samples would miss the dynamics: not in the domain.
  const double fast = schur.t.diagonal().cwiseAbs().maxCoeff() / s;
  const double slow = schur.decay_rate / s;
  if (!(fast * window.lo <= 0.1 && slow * window.hi >= 10.0)) {
    return {infinity, cvector(), schur.decay_rate, cvector()};
  }
  const int samples = window.samples;
  const cmatrix k_hat = k / s;
  const Eigen::Index size = a.rows();
  std::vector<double> ell(static_cast<std::size_t>(samples));
  std::vector<cmatrix> g(with_slope ? static_cast<std::size_t>(samples) : 0);
  std::vector<double> norms(static_cast<std::size_t>(samples));
  std::vector<double> tau(static_cast<std::size_t>(samples));
  int used = samples;
  for (int i = 0; i < samples; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    tau[ui] = window.lo * std::pow(window.hi / window.lo, static_cast<double>(i) / (samples - 1));
    const cmatrix e = exponential(cmatrix(-k_hat * tau[ui]));
    const cmatrix gram = e.adjoint() * e;
    const cmatrix partial = gram_power(gram, schatten_half - 1);
    norms[ui] = (partial * gram).trace().real();
    if (!std::isfinite(norms[ui])) return {infinity, cvector(), schur.decay_rate, cvector()};
    ell[ui] = norms[ui] > 0.0 ? std::log(norms[ui]) / (2.0 * schatten_half) : -infinity;
    if (with_slope) g[ui] = partial * e.adjoint();
    // ‖E(τ + σ)‖ ≤ ‖E(τ)‖·‖E(σ)‖ ≤ e^{ℓ_i}·max_σ ‖E(σ)‖: once e^{ℓ_i} < e^{−30}
    // no later sample carries weight in the soft maximum.
    if (ell[ui] < -30.0) {
      used = i + 1;
      break;
    }
  }
  ell.resize(static_cast<std::size_t>(used));
  double top = -infinity;
  for (const double l : ell) top = std::max(top, l);
  double sum = 0.0;
  for (const double l : ell) sum += std::exp(softness * (l - top));
  const double value = top + std::log(sum) / softness;
  loop_value out{value, cvector(), schur.decay_rate, cvector()};
  if (!with_slope) return out;
  cmatrix b_hat = cmatrix::Zero(size, size);
  cmatrix block = cmatrix::Zero(2 * size, 2 * size);
  for (int i = 0; i < used; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    const double weight = std::exp(softness * (ell[ui] - top)) / sum;
    if (weight < 1e-14) continue;
    block.topLeftCorner(size, size) = -k_hat * tau[ui];
    block.bottomRightCorner(size, size) = -k_hat * tau[ui];
    block.topRightCorner(size, size) = g[ui] * tau[ui];
    b_hat -= (weight / norms[ui]) * exponential(block).topRightCorner(size, size);
  }
  const double gamma = (b_hat * k_hat).trace().real() / (n * s);
  cmatrix b = b_hat / s;
  b.diagonal().array() -= gamma;
  // 2 Re tr(B' dK) with B' = B/2; slope_j = (B' A)_{σ(j), j}.
  out.slope.resize(size);
  for (Eigen::Index j = 0; j < size; ++j) {
    const Eigen::Index row = pairing.empty() ? j : pairing[static_cast<std::size_t>(j)];
    out.slope(j) = 0.5 * b.row(row).transpose().cwiseProduct(a.col(j)).sum();
  }
  return out;
}

}  // namespace formation::core::detail
