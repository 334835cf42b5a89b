#include <Eigen/Eigenvalues>

#include "eigen_kernels.hpp"

namespace formation::core::detail {

cvector kernels<double>::eigenvalues(const matrix& m) {
  return Eigen::EigenSolver<matrix>(m, /*computeEigenvectors=*/false).eigenvalues();
}

void kernels<double>::eigen_decomposition(const matrix& m, cvector& values, cmatrix& x) {
  const Eigen::EigenSolver<matrix> solver(m, /*computeEigenvectors=*/true);
  values = solver.eigenvalues();
  x = solver.eigenvectors();
}

}  // namespace formation::core::detail
