#pragma once
// Reference computations for tests of Lyapunov-based figures: dense gains
// and Kronecker-form Lyapunov solves, independent of the core's Schur solvers.
#include <Eigen/Dense>
#include <cmath>
#include <vector>

namespace formation::test {

// K = A·(D P) with (D P)_{k,j} = d_k·[σ(k) = j], built as a dense product.
inline Eigen::MatrixXcd gain_matrix(const Eigen::MatrixXcd& a, const Eigen::VectorXcd& d,
                                    const std::vector<int>& pairing) {
  const Eigen::Index n = a.rows();
  Eigen::MatrixXcd dp = Eigen::MatrixXcd::Zero(n, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Index j = pairing.empty() ? k : pairing[static_cast<std::size_t>(k)];
    dp(k, j) = d(k);
  }
  return a * dp;
}

// Kᴴ P + P K = C as the n²×n² system (I ⊗ Kᴴ + Kᵀ ⊗ I) vec P = vec C.
inline Eigen::MatrixXcd kronecker_lyapunov(const Eigen::MatrixXcd& k, const Eigen::MatrixXcd& c) {
  const Eigen::Index n = k.rows();
  Eigen::MatrixXcd big = Eigen::MatrixXcd::Zero(n * n, n * n);
  const Eigen::MatrixXcd kh = k.adjoint();
  for (Eigen::Index j = 0; j < n; ++j) {
    big.block(j * n, j * n, n, n) += kh;
    for (Eigen::Index i = 0; i < n; ++i) {
      big.block(i * n, j * n, n, n).diagonal().array() += k(j, i);
    }
  }
  const Eigen::VectorXcd vec_c = Eigen::Map<const Eigen::VectorXcd>(c.data(), n * n);
  const Eigen::VectorXcd vec_p = big.partialPivLu().solve(vec_c);
  return Eigen::Map<const Eigen::MatrixXcd>(vec_p.data(), n, n);
}

inline double kronecker_lq_cost(const Eigen::MatrixXcd& k, double r) {
  const Eigen::Index n = k.rows();
  return kronecker_lyapunov(k, Eigen::MatrixXcd::Identity(n, n) + r * k.adjoint() * k)
      .trace()
      .real();
}

// min_c J(c·K) = 2√(r a b) with a, b the traces for the right-hand sides I and KᴴK.
inline double kronecker_best_scaled_cost(const Eigen::MatrixXcd& k, double r) {
  const Eigen::Index n = k.rows();
  const double a = kronecker_lyapunov(k, Eigen::MatrixXcd::Identity(n, n)).trace().real();
  const double b = kronecker_lyapunov(k, k.adjoint() * k).trace().real();
  return 2.0 * std::sqrt(r * a * b);
}

}  // namespace formation::test
