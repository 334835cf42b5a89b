// Schur-based Lyapunov solves, rate certificates and the matrix exponential
// of the quality report (docs/stabilizers.md).
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <utility>

#include "eigen_kernels.hpp"
#include "formation/core/lyapunov.hpp"
#include "quality_detail.hpp"

namespace formation::core::detail {
namespace {

constexpr double eps = std::numeric_limits<double>::epsilon();
constexpr double infinity = std::numeric_limits<double>::infinity();

// Scaling and squaring (Golub & Van Loan, Alg. 9.3.1): A/2^j with ‖A/2^j‖∞ ≤ 1/2,
// N/D the (6, 6) Padé approximant of e^x, then j squarings. The truncation
// error of the approximant is below 1e-15 relative at that scale.
template <class M>
M pade_exponential(const M& a) {
  const double norm = a.cwiseAbs().rowwise().sum().maxCoeff();
  const int j = norm > 0.5 ? static_cast<int>(std::ceil(std::log2(norm / 0.5))) : 0;
  const M x0 = a / std::ldexp(1.0, j);
  const Eigen::Index n = a.rows();
  constexpr int q = 6;
  double c = 0.5;
  M x = x0;
  M numerator = M::Identity(n, n) + c * x0;
  M denominator = M::Identity(n, n) - c * x0;
  for (int k = 2; k <= q; ++k) {
    c = c * (q - k + 1) / (k * (2 * q - k + 1));
    x = (x0 * x).eval();
    numerator += c * x;
    denominator += (k % 2 == 0 ? c : -c) * x;
  }
  M e = denominator.partialPivLu().solve(numerator);
  for (int k = 0; k < j; ++k) e = (e * e).eval();
  return e;
}

}  // namespace

rmatrix exponential(const rmatrix& a) { return pade_exponential(a); }
cmatrix exponential(const cmatrix& a) { return pade_exponential(a); }

loop_schur schur_of(cmatrix f) {
  loop_schur s;
  s.real = is_real(f);
  (void)detail::complex_schur_form(f, s.t, s.u);
  s.f = std::move(f);
  return s;
}

std::optional<cmatrix> solve_triangular_lyapunov(const cmatrix& s, const cmatrix& r) {
  const Eigen::Index n = s.rows();
  const cmatrix lower = s.adjoint();
  cmatrix shifted = lower;
  cmatrix x(n, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    // (Sᴴ + s_jj I) x_j = r_j − X_{:,<j} S_{<j,j}
    cvector rhs = r.col(j);
    if (j > 0) rhs.noalias() -= x.leftCols(j) * s.col(j).head(j);
    shifted.diagonal() = lower.diagonal().array() + s(j, j);
    if ((shifted.diagonal().array() == complex(0.0)).any()) return std::nullopt;
    x.col(j) = shifted.triangularView<Eigen::Lower>().solve(rhs);
  }
  return x;
}

std::optional<cmatrix> solve_lyapunov(const loop_schur& s, const cmatrix& c) {
  // Fᴴ P + P F = −C with F = U T Uᴴ: Tᴴ X + X T = −Uᴴ C U, P = U X Uᴴ.
  const cmatrix r = -(s.u.adjoint() * c * s.u);
  const auto x = solve_triangular_lyapunov(s.t, r);
  if (!x) return std::nullopt;
  cmatrix p = s.u * *x * s.u.adjoint();
  return cmatrix(0.5 * (p + p.adjoint()));
}

double sqrt_condition(const cmatrix& p) {
  const Eigen::Index n = p.rows();
  const Eigen::SelfAdjointEigenSolver<cmatrix> eigen(p, Eigen::EigenvaluesOnly);
  const Eigen::VectorXd& lambda = eigen.eigenvalues();
  // Computed eigenvalues of a Hermitian matrix are within c·n·ε‖P‖ of the true ones.
  const double rounding = 4.0 * static_cast<double>(n) * eps * p.norm();
  const double smallest = lambda(0) - rounding;
  if (!(smallest > 0.0)) return infinity;
  return std::sqrt((lambda(n - 1) + rounding) / smallest);
}

std::optional<cmatrix> certify_rate(const loop_schur& s, double alpha) {
  const Eigen::Index n = s.t.rows();
  // G = −F − αI = U (−T − αI) Uᴴ, and Uᴴ (2I) U = 2I.
  cmatrix g_schur = -s.t;
  g_schur.diagonal().array() -= alpha;
  const auto x = solve_triangular_lyapunov(g_schur, 2.0 * cmatrix::Identity(n, n));
  if (!x) return std::nullopt;
  cmatrix p = s.u * *x * s.u.adjoint();
  p = (0.5 * (p + p.adjoint())).eval();
  const double p_norm = p.norm();
  if (!std::isfinite(p_norm)) return std::nullopt;
  cmatrix g = -s.f;
  g.diagonal().array() -= alpha;
  const cmatrix gp = g.adjoint() * p;
  const cmatrix residual = gp + gp.adjoint() - 2.0 * cmatrix::Identity(n, n);
  const double rounding = 4.0 * static_cast<double>(n) * eps * g.norm() * p_norm;
  if (!(residual.norm() + rounding < 1.0)) return std::nullopt;
  if (!prove_positive_definite(p)) return std::nullopt;
  return p;
}

decay_certificate certify_decay(const loop_schur& s, double decay_rate, const interrupt& stop) {
  decay_certificate out{-infinity, 0.0, infinity};
  if (!(decay_rate > 0.0) || !certify_rate(s, 0.0)) return out;
  const double tolerance = 1e-3 * decay_rate;
  double lo = 0.0;
  double hi = decay_rate;
  // Most loops certify right at the top: try it before bisecting.
  const double top = decay_rate - tolerance;
  stop.check("the decay-rate certificate");
  if (certify_rate(s, top)) {
    lo = top;
  } else {
    hi = top;
    while (hi - lo > tolerance) {
      stop.check("the decay-rate certificate");
      const double mid = 0.5 * (lo + hi);
      (certify_rate(s, mid) ? lo : hi) = mid;
    }
  }
  out.rate = lo;
  stop.check("the decay-rate certificate");
  // The a-priori bound at half the certified rate: a moderate √cond(P).
  const double tail = 0.5 * lo;
  if (tail > 0.0) {
    if (const auto p = certify_rate(s, tail)) {
      out.tail_rate = tail;
      out.tail_bound = sqrt_condition(*p);
    }
  }
  return out;
}

double spectral_norm(const cmatrix& m) { return singular_values(m)(0); }

}  // namespace formation::core::detail
