#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "eigen_kernels.hpp"

namespace formation::core::detail {

cvector kernels<complex>::eigenvalues(const matrix& m) {
  return Eigen::ComplexEigenSolver<matrix>(m, /*computeEigenvectors=*/false).eigenvalues();
}

void kernels<complex>::eigen_decomposition(const matrix& m, cvector& values, cmatrix& x) {
  const Eigen::ComplexEigenSolver<matrix> solver(m, /*computeEigenvectors=*/true);
  values = solver.eigenvalues();
  x = solver.eigenvectors();
}

cmatrix left_eigenvectors(const cmatrix& x) { return Eigen::PartialPivLU<cmatrix>(x).inverse(); }

}  // namespace formation::core::detail
