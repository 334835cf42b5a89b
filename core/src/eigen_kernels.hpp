#pragma once
// Internal: real/complex dispatch for the stabilizer's inner loops. The real
// path (real Φ, real D, MATH.md §3 sign rule) uses real arithmetic and the
// real Schur form, several times faster than the complex path.
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "formation/core/linalg.hpp"

namespace formation::core::detail {

template <class Scalar>
struct kernels;

template <>
struct kernels<double> {
  using matrix = rmatrix;
  using vector = rvector;
  static cvector eigenvalues(const matrix& m) {
    return Eigen::EigenSolver<matrix>(m, false).eigenvalues();
  }
  // Eigenvalues and right eigenvectors (columns of x).
  static void eigen_decomposition(const matrix& m, cvector& values, cmatrix& x) {
    const Eigen::EigenSolver<matrix> solver(m, true);
    values = solver.eigenvalues();
    x = solver.eigenvectors();
  }
  static matrix from(const cmatrix& m) { return m.real(); }
  static vector from(const cvector& v) { return v.real(); }
  static double real_part(double v) { return v; }
};

template <>
struct kernels<complex> {
  using matrix = cmatrix;
  using vector = cvector;
  static cvector eigenvalues(const matrix& m) {
    return Eigen::ComplexEigenSolver<matrix>(m, false).eigenvalues();
  }
  static void eigen_decomposition(const matrix& m, cvector& values, cmatrix& x) {
    const Eigen::ComplexEigenSolver<matrix> solver(m, true);
    values = solver.eigenvalues();
    x = solver.eigenvectors();
  }
  static matrix from(const cmatrix& m) { return m; }
  static vector from(const cvector& v) { return v; }
  static double real_part(complex v) { return v.real(); }
};

}  // namespace formation::core::detail
