// The LQ cost and the transient surrogate of K = A·D·P with their slopes in d,
// each from one complex Schur form of K and two Lyapunov solves
// (docs/stabilizers.md).
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>

#include "eigen_kernels.hpp"
#include "objectives_detail.hpp"
#include "quality_detail.hpp"

namespace formation::core::detail {
namespace {

constexpr double infinity = std::numeric_limits<double>::infinity();

loop_value unstable(double decay_rate) { return {infinity, cvector(), decay_rate, cvector()}; }

// slope_j = (B A)_{σ(j), j} for B = U B̃ Uᴴ: the coefficient of δd_j in
// tr(B dK), dK = A·diag(δd)·P, since tr(B A diag(δd) P) = Σ_j (P B A)_{jj} δd_j
// and (P M)_{jj} = M_{σ(j), j}.
cvector slope_of(const gain_schur& s, const cmatrix& b_schur, const cmatrix& a,
                 const std::vector<int>& pairing) {
  const cmatrix left = s.u * b_schur;       // U B̃
  const cmatrix right = s.u.adjoint() * a;  // Uᴴ A
  const Eigen::Index n = a.rows();
  cvector slope(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::Index row = pairing.empty() ? j : pairing[static_cast<std::size_t>(j)];
    slope(j) = left.row(row).transpose().cwiseProduct(right.col(j)).sum();
  }
  return slope;
}

// Cholesky of a Hermitian X̃, or nullopt when it is not numerically positive definite.
std::optional<Eigen::LLT<cmatrix>> positive_definite(const cmatrix& x) {
  Eigen::LLT<cmatrix> llt(x);
  if (llt.info() != Eigen::Success) return std::nullopt;
  if (!(llt.matrixLLT().diagonal().real().array() > 0.0).all()) return std::nullopt;
  return llt;
}

// min Re λ(K) = Re T_ii for one i; with right and left eigenvectors v, w of
// T for T_ii (back and forward substitution), dλ = wᴴ dT v / (wᴴ v), so in
// the convention of slope_of B̃ = v wᴴ / (2 wᴴ v) and d Re λ = 2 Re Σ slope δd.
// Empty when wᴴ v is tiny against ‖v‖‖w‖ (a nearly multiple eigenvalue,
// where min Re λ has no useful derivative).
cvector decay_slope_of(const gain_schur& s, const cmatrix& a, const std::vector<int>& pairing) {
  const cmatrix& t = s.t;
  const Eigen::Index n = t.rows();
  Eigen::Index i = 0;
  t.diagonal().real().minCoeff(&i);
  const complex lambda = t(i, i);
  const double tiny = 1e-300;
  cvector v = cvector::Zero(n);
  v(i) = 1.0;
  for (Eigen::Index j = i - 1; j >= 0; --j) {
    const complex sum =
        t.row(j).segment(j + 1, i - j).transpose().cwiseProduct(v.segment(j + 1, i - j)).sum();
    const complex gap = t(j, j) - lambda;
    if (std::abs(gap) < tiny) return {};
    v(j) = -sum / gap;
  }
  cvector w = cvector::Zero(n);  // holds conj(w)
  w(i) = 1.0;
  for (Eigen::Index j = i + 1; j < n; ++j) {
    const complex sum = w.segment(i, j - i).cwiseProduct(t.col(j).segment(i, j - i)).sum();
    const complex gap = lambda - t(j, j);
    if (std::abs(gap) < tiny) return {};
    w(j) = sum / gap;
  }
  const complex overlap = w.cwiseProduct(v).sum();  // wᴴ v
  if (!(std::abs(overlap) > 1e-8 * v.norm() * w.norm())) return {};
  // B̃ is rank one: slope_j = (U v)_{σ(j)} · (wᴴ Uᴴ A)_j / (2 wᴴ v), in O(n²).
  const cvector right = s.u * v;
  const cvector left = (w.transpose() * s.u.adjoint() * a).transpose();
  cvector slope(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::Index row = pairing.empty() ? j : pairing[static_cast<std::size_t>(j)];
    slope(j) = right(row) * left(j) / (2.0 * overlap);
  }
  return slope;
}

}  // namespace

cmatrix paired_gain(const cmatrix& a, const cvector& d, const std::vector<int>& pairing) {
  const Eigen::Index n = a.rows();
  cmatrix k(n, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::Index column = pairing.empty() ? j : pairing[static_cast<std::size_t>(j)];
    k.col(column) = d(j) * a.col(j);
  }
  return k;
}

gain_schur schur_of_gain(const cmatrix& k) {
  gain_schur s;
  (void)detail::complex_schur_form(k, s.t, s.u);
  s.decay_rate = s.t.diagonal().real().minCoeff();
  return s;
}

std::optional<cmatrix> solve_schur_lyapunov(const gain_schur& s, const cmatrix& c) {
  auto x = solve_triangular_lyapunov(s.t, c);
  if (!x) return std::nullopt;
  return cmatrix(0.5 * (*x + x->adjoint()));
}

std::optional<cmatrix> solve_schur_dual_lyapunov(const gain_schur& s, const cmatrix& w) {
  // S = R Tᴴ R is upper triangular; Sᴴ Z + Z S = R W̃ R, Ỹ = R Z R.
  const cmatrix flipped = s.t.adjoint().reverse();
  auto z = solve_triangular_lyapunov(flipped, w.reverse());
  if (!z) return std::nullopt;
  const cmatrix y = z->reverse();
  return cmatrix(0.5 * (y + y.adjoint()));
}

// J = tr P, Kᴴ P + P K = I + r KᴴK. Differentiating,
//   Kᴴ dP + dP K = dKᴴ G + Gᴴ dK,  G = rK − P,
// and with K L + L Kᴴ = I, tr dP = tr((Kᴴ dP + dP K) L) = 2 Re tr(L Gᴴ dK).
// In Schur coordinates G̃ = rT − X̃, so B̃ = L̃ G̃ᴴ = L̃ (r Tᴴ − X̃).
loop_value lq_value(const cmatrix& a, const cvector& d, const std::vector<int>& pairing,
                    double effort_weight, bool with_slope) {
  const gain_schur s = schur_of_gain(paired_gain(a, d, pairing));
  if (!(s.decay_rate > 0.0)) return unstable(s.decay_rate);
  const Eigen::Index n = a.rows();
  cmatrix rhs = effort_weight * (s.t.adjoint() * s.t);
  rhs.diagonal().array() += 1.0;
  const auto x = solve_schur_lyapunov(s, rhs);
  if (!x || !positive_definite(*x)) return unstable(s.decay_rate);
  const double value = x->trace().real();
  if (!std::isfinite(value)) return unstable(s.decay_rate);
  loop_value out{value, cvector(), s.decay_rate, cvector()};
  if (!with_slope) return out;
  const auto l = solve_schur_dual_lyapunov(s, cmatrix::Identity(n, n));
  if (!l) return unstable(s.decay_rate);
  const cmatrix b = *l * (effort_weight * s.t.adjoint() - *x);
  out.slope = slope_of(s, b, a, pairing);
  out.decay_slope = decay_slope_of(s, a, pairing);
  return out;
}

// f_p = (log tr P^p + log tr P^{−p})/p, Kᴴ P + P K = 2I. Differentiating,
//   Kᴴ dP + dP K = −(dKᴴ P + P dK),
//   df = tr(dP W),  W = P^{p−1}/tr P^p − P^{−p−1}/tr P^{−p},
// and with K Z + Z Kᴴ = W, tr(dP W) = −tr((dKᴴ P + P dK) Z) = 2 Re tr(−Z P dK).
// The sums are taken relative to λ_max and λ_min of P, so large p cannot overflow.
loop_value transient_value(const cmatrix& a, const cvector& d, const std::vector<int>& pairing,
                           double power, bool with_slope) {
  const gain_schur s = schur_of_gain(paired_gain(a, d, pairing));
  if (!(s.decay_rate > 0.0)) return unstable(s.decay_rate);
  const Eigen::Index n = a.rows();
  const auto x = solve_schur_lyapunov(s, 2.0 * cmatrix::Identity(n, n));
  if (!x || !positive_definite(*x)) return unstable(s.decay_rate);
  const Eigen::SelfAdjointEigenSolver<cmatrix> eigen(*x);
  const rvector& lambda = eigen.eigenvalues();
  const double smallest = lambda(0);
  const double largest = lambda(n - 1);
  if (!(smallest > 0.0) || !std::isfinite(largest)) return unstable(s.decay_rate);
  const rvector up = (lambda.array() / largest).pow(power);     // (λ/λ_max)^p
  const rvector down = (smallest / lambda.array()).pow(power);  // (λ_min/λ)^p
  const double up_sum = up.sum();
  const double down_sum = down.sum();
  const double value =
      std::log(largest / smallest) + (std::log(up_sum) + std::log(down_sum)) / power;
  if (!std::isfinite(value)) return unstable(s.decay_rate);
  loop_value out{value, cvector(), s.decay_rate, cvector()};
  if (!with_slope) return out;
  // W in the eigenbasis of P: λ^{p−1}/Σλ^p − λ^{−p−1}/Σλ^{−p}.
  const rvector w_diagonal =
      (up.array() / lambda.array()) / up_sum - (down.array() / lambda.array()) / down_sum;
  const cmatrix& v = eigen.eigenvectors();
  const cmatrix w = v * w_diagonal.cast<complex>().asDiagonal() * v.adjoint();
  const auto z = solve_schur_dual_lyapunov(s, cmatrix(0.5 * (w + w.adjoint())));
  if (!z) return unstable(s.decay_rate);
  out.slope = slope_of(s, cmatrix(-(*z * *x)), a, pairing);
  return out;
}

}  // namespace formation::core::detail
