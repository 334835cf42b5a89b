// The sampled transient peak of K = A·D·P and its slope in d
// (docs/stabilizers.md): a smooth, scale-free stand-in for max_t ‖e^{−Kt}‖₂.
#include <cmath>
#include <limits>

#include "formation/core/spectrum.hpp"
#include "objectives_detail.hpp"
#include "quality_detail.hpp"

namespace formation::core::detail {
namespace {

constexpr double infinity = std::numeric_limits<double>::infinity();
constexpr int schatten_half = 4;   // m: ‖E‖₂ ≤ (tr (EᴴE)^m)^{1/2m} ≤ n^{1/2m}‖E‖₂
constexpr double softness = 16.0;  // p of the soft maximum over the samples
// Samples per doubling of τ: sample i + per_octave is the square of sample i.
constexpr int per_octave = 5;

// The time scales of K̂ = K/s, s = Re tr K / n, from the eigenvalues of K.
struct gain_scales {
  double s = 0.0;
  double decay_rate = 0.0;  // min Re λ(K)
  double fast = 0.0;        // max |λ(K̂)|
  double slow = 0.0;        // min Re λ(K̂)
};
gain_scales scales_of(const cmatrix& k) {
  const cvector lambda = eigenvalues(k);
  gain_scales out;
  out.s = k.trace().real() / static_cast<double>(k.rows());
  out.decay_rate = lambda.real().minCoeff();
  out.fast = lambda.cwiseAbs().maxCoeff() / out.s;
  out.slow = out.decay_rate / out.s;
  return out;
}

}  // namespace

// With K̂ = K/s, s = Re tr K / n (s > 0 for a stable K, so K̂ is unchanged by
// K → cK), E_i = e^{−K̂τ_i} on the grid τ_i = lo·2^{i/5} of the window,
// N_i = tr (E_iᴴE_i)^m, ℓ_i = log N_i / 2m ≥ log ‖E_i‖₂:
//   Φ = (1/p) log Σ_i e^{p ℓ_i}   (≥ max_i ℓ_i, within log N / p of it).
// τ_{i+5} = 2τ_i, so E_{i+5} = E_i²: five exponentials and one product per
// further sample.
// Slope: dℓ_i = Re tr(G_i dE_i)/N_i with G_i = (E_iᴴE_i)^{m−1}E_iᴴ. Along a
// chain i, i + 5, i + 10, … the squaring dE_{i+5} = dE_i E_i + E_i dE_i turns
// tr(W dE_{i+5}) into tr((E_i W + W E_i) dE_i), so the weights ω_j G_j / N_j
// of a whole chain (ω the soft-max weights) gather into one W at its first
// sample, and tr(W dE) = −tr(X dK̂) for X = ∫₀^τ e^{−K̂σ} W e^{−K̂(τ−σ)} dσ,
// the upper-right block of exp([[−K̂τ, Wτ], [0, −K̂τ]]) (Van Loan). Then
// dΦ = Re tr(B̂ dK̂), B̂ = −Σ_chains X, and
// dK̂ = dK/s − K̂ Re tr(dK)/(n s) gives dΦ = Re tr((B̂/s − γ I) dK),
// γ = Re tr(B̂ K̂)/(n s).
peak_window window_of(const cmatrix& a, const cvector& d, const std::vector<int>& pairing) {
  const gain_scales g = scales_of(paired_gain(a, d, pairing));
  peak_window w;
  // An unstable d has no time scales: the default window, on which its
  // measure is +∞ all the same (sampled_peak_value).
  if (!(g.s > 0.0) || !(g.decay_rate > 0.0)) return w;
  w.lo = 1e-2 / g.fast;
  w.hi = 1e2 / g.slow;
  // From lo to the first τ_i ≥ hi.
  w.samples = 1 + static_cast<int>(std::ceil(per_octave * std::log2(w.hi / w.lo)));
  return w;
}

namespace {

// The samples, Φ and its slope for K̂ = K/s held as M: rmatrix when K is
// real (its exponentials are then real, at a quarter of the complex work),
// cmatrix otherwise. `decay_rate` is min Re λ(K), for the result.
template <class M>
loop_value sampled_peak_of(const M& k_hat, double s, const cmatrix& a,
                           const std::vector<int>& pairing, const peak_window& window,
                           bool with_slope, double decay_rate) {
  const auto samples = static_cast<std::size_t>(std::max(1, window.samples));
  const Eigen::Index size = a.rows();
  const double n = static_cast<double>(size);
  std::vector<double> ell, norms, tau;
  std::vector<M> e, g;  // E_i, and G_i with the slope
  for (std::size_t i = 0; i < samples; ++i) {
    tau.push_back(window.lo * std::exp2(static_cast<double>(i) / per_octave));
    e.push_back(i < per_octave ? exponential(M(-k_hat * tau[i]))
                               : M(e[i - per_octave] * e[i - per_octave]));
    // Without the slope only the last five are needed.
    if (!with_slope && i >= per_octave) e[i - per_octave].resize(0, 0);
    const M gram = e[i].adjoint() * e[i];
    const M square = gram * gram;
    const M partial = square * gram;  // (EᴴE)^{m−1}, m = 4
    // tr(P·G) = Σ P_ij G_ji without forming the product.
    norms.push_back(std::real(partial.cwiseProduct(gram.transpose()).sum()));
    if (!std::isfinite(norms[i])) return {infinity, cvector(), decay_rate, cvector()};
    ell.push_back(norms[i] > 0.0 ? std::log(norms[i]) / (2.0 * schatten_half) : -infinity);
    if (with_slope) g.push_back(partial * e[i].adjoint());
    // ‖E(τ + σ)‖ ≤ ‖E(τ)‖·‖E(σ)‖ ≤ e^{ℓ_i}·max_σ ‖E(σ)‖: once e^{ℓ_i} < e^{−30}
    // no later sample carries weight in the soft maximum.
    if (ell[i] < -30.0) break;
  }
  const std::size_t used = ell.size();
  double top = -infinity;
  for (const double l : ell) top = std::max(top, l);
  double sum = 0.0;
  for (const double l : ell) sum += std::exp(softness * (l - top));
  const double value = top + std::log(sum) / softness;
  loop_value out{value, cvector(), decay_rate, cvector()};
  if (!with_slope) return out;
  M b_hat = M::Zero(size, size);
  M block = M::Zero(2 * size, 2 * size);
  for (std::size_t first = 0; first < std::min<std::size_t>(per_octave, used); ++first) {
    // W of the chain first, first + 5, …, gathered from its last sample down.
    std::size_t last = first;
    while (last + per_octave < used) last += per_octave;
    M w = M::Zero(size, size);
    bool weighed = false;
    for (std::size_t i = last;; i -= per_octave) {
      if (weighed) w = (e[i] * w + w * e[i]).eval();  // from sample i + 5 to i
      const double weight = std::exp(softness * (ell[i] - top)) / sum;
      if (weight >= 1e-14) {
        w += (weight / norms[i]) * g[i];
        weighed = true;
      }
      if (i == first) break;
    }
    if (!weighed) continue;
    block.topLeftCorner(size, size) = -k_hat * tau[first];
    block.bottomRightCorner(size, size) = -k_hat * tau[first];
    block.topRightCorner(size, size) = w * tau[first];
    b_hat -= exponential(block).topRightCorner(size, size);
  }
  const double gamma = std::real((b_hat * k_hat).trace()) / (n * s);
  M b = b_hat / s;
  b.diagonal().array() -= gamma;
  // 2 Re tr(B' dK) with B' = B/2; slope_j = (B' A)_{σ(j), j}.
  out.slope.resize(size);
  for (Eigen::Index j = 0; j < size; ++j) {
    const Eigen::Index row = pairing.empty() ? j : pairing[static_cast<std::size_t>(j)];
    out.slope(j) =
        0.5 * b.row(row).transpose().template cast<complex>().cwiseProduct(a.col(j)).sum();
  }
  return out;
}

}  // namespace

loop_value sampled_peak_value(const cmatrix& a, const cvector& d, const std::vector<int>& pairing,
                              const peak_window& window, bool with_slope) {
  const cmatrix k = paired_gain(a, d, pairing);
  const gain_scales g = scales_of(k);
  loop_value outside{infinity, cvector(), g.decay_rate, cvector()};
  if (!(g.decay_rate > 0.0) || !(g.s > 0.0)) return outside;
  // Outside the window's reach (time scales of K̂ within a decade of its ends)
  // the samples would miss the dynamics: not in the domain.
  if (!(g.fast * window.lo <= 0.1 && g.slow * window.hi >= 10.0)) return outside;
  if (is_real(k)) {
    return sampled_peak_of(rmatrix(k.real() / g.s), g.s, a, pairing, window, with_slope,
                           g.decay_rate);
  }
  return sampled_peak_of(cmatrix(k / g.s), g.s, a, pairing, window, with_slope, g.decay_rate);
}

}  // namespace formation::core::detail
