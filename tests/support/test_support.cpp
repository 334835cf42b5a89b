#include "support/test_support.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace formation::test {

Eigen::VectorXcd reference_eigenvalues(const Eigen::MatrixXcd& m) {
  Eigen::ComplexEigenSolver<Eigen::MatrixXcd> solver(m, /*computeEigenvectors=*/false);
  return solver.eigenvalues();
}

cplx reference_determinant(const Eigen::MatrixXcd& m) {
  return Eigen::FullPivLU<Eigen::MatrixXcd>(m).determinant();
}

}  // namespace formation::test
