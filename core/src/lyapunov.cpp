#include "formation/core/lyapunov.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>

#include "eigen_kernels.hpp"

namespace formation::core {

lyapunov_certificate certify_right_half_plane(const cmatrix& m) {
  const Eigen::Index n = m.rows();
  lyapunov_certificate out;
  cmatrix t;  // M = U T Uᴴ, T upper triangular
  cmatrix u;
  if (!detail::complex_schur_form(m, t, u)) return out;
  // Tᴴ X + X T = Uᴴ (2I) U = 2I, entry by entry in row-major order:
  // X_ij (conj(T_ii) + T_jj) = C_ij − Σ_{k<i} conj(T_ki) X_kj − Σ_{k<j} X_ik T_kj.
  cmatrix x = cmatrix::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      complex rhs = i == j ? complex(2.0) : complex(0.0);
      for (Eigen::Index k = 0; k < i; ++k) rhs -= std::conj(t(k, i)) * x(k, j);
      for (Eigen::Index k = 0; k < j; ++k) rhs -= x(i, k) * t(k, j);
      const complex denominator = std::conj(t(i, i)) + t(j, j);
      if (denominator == complex(0.0)) return out;  // an eigenvalue on the imaginary axis
      x(i, j) = rhs / denominator;
    }
  }
  cmatrix p = u * x * u.adjoint();
  p = (0.5 * (p + p.adjoint())).eval();
  out.p_norm = p.norm();
  if (!std::isfinite(out.p_norm)) return out;
  const cmatrix residual = m.adjoint() * p + p * m - 2.0 * cmatrix::Identity(n, n);
  out.residual = residual.norm();
  out.rounding =
      4.0 * static_cast<double>(n) * std::numeric_limits<double>::epsilon() * m.norm() * out.p_norm;
  const std::optional<double> shift = prove_positive_definite(p);
  out.definiteness_shift = shift.value_or(0.0);
  out.certified = shift.has_value() && out.residual + out.rounding < 1.0;
  return out;
}

std::optional<double> prove_positive_definite(const cmatrix& p) {
  const Eigen::Index n = p.rows();
  const double u = 0.5 * std::numeric_limits<double>::epsilon();
  const double ku = static_cast<double>(2 * n + 4) * u;
  if (!(ku < 0.25)) return std::nullopt;
  const double gamma = ku / (1.0 - ku);
  const double trace = p.diagonal().real().sum();
  if (!(trace > 0.0) || !std::isfinite(trace)) return std::nullopt;
  // Rounded up a little: the shift itself is computed in floating point.
  const double shift = gamma / (1.0 - 2.0 * gamma) * trace * (1.0 + 4.0 * u);
  cmatrix shifted = p;
  shifted.diagonal().array() -= shift;
  const Eigen::LLT<cmatrix> cholesky(shifted);
  if (cholesky.info() != Eigen::Success) return std::nullopt;
  return shift;
}

}  // namespace formation::core
