#pragma once
// Internal: real/complex dispatch for the stabilizer's inner loops. The real
// path (real Φ, real D, docs/mathematics.md §3 sign rule) uses real arithmetic and the
// real Schur form, several times faster than the complex path. The solvers
// are instantiated once, in eigen_kernels_{real,complex}.cpp: Eigen's
// eigenvalue templates are the heaviest part of the build.
#include <cmath>

#include "formation/core/linalg.hpp"

namespace formation::core::detail {

template <class Scalar>
struct kernels;

template <>
struct kernels<double> {
  using matrix = rmatrix;
  using vector = rvector;
  static cvector eigenvalues(const matrix& m);
  // Eigenvalues and right eigenvectors (columns of x).
  static void eigen_decomposition(const matrix& m, cvector& values, cmatrix& x);
  static matrix from(const cmatrix& m) { return m.real(); }
  static vector from(const cvector& v) { return v.real(); }
};

template <>
struct kernels<complex> {
  using matrix = cmatrix;
  using vector = cvector;
  static cvector eigenvalues(const matrix& m);
  static void eigen_decomposition(const matrix& m, cvector& values, cmatrix& x);
  static matrix from(const cmatrix& m) { return m; }
  static vector from(const cvector& v) { return v; }
};

// The similarity S⁻¹·diag(d)·A·S with S = diag(√|d_i|), 1 where d_i
// vanishes (docs/stabilizers.md §9): `root` is S's diagonal and
// `signed_root` that of diag(d)·S⁻¹, so that the scaled matrix is
// diag(signed_root)·A·diag(root) and, for A·diag(d), diag(root)·A·diag(signed_root).
template <class Vector>
void split_scaling(const Vector& d, rvector& root, Vector& signed_root) {
  root = d.cwiseAbs().unaryExpr([](double v) { return v > 0.0 ? std::sqrt(v) : 1.0; });
  signed_root = d.cwiseQuotient(root.template cast<typename Vector::Scalar>());
}

// Products of a complex and a real matrix as two real products, and of two
// complex matrices.
[[nodiscard]] inline cmatrix product(const cmatrix& x, const rmatrix& b) {
  cmatrix out(x.rows(), b.cols());
  out.real().noalias() = x.real() * b;
  out.imag().noalias() = x.imag() * b;
  return out;
}
[[nodiscard]] inline cmatrix product(const rmatrix& b, const cmatrix& x) {
  cmatrix out(b.rows(), x.cols());
  out.real().noalias() = b * x.real();
  out.imag().noalias() = b * x.imag();
  return out;
}
[[nodiscard]] inline cmatrix product(const cmatrix& x, const cmatrix& b) { return x * b; }

// The complex Schur form m = u t uᴴ (t upper triangular); false when its QR
// iteration did not converge. For an m with an imaginary part it equals
// Eigen::ComplexSchur's bit for bit; a real m takes real_schur_form below,
// about four times faster.
bool complex_schur_form(const cmatrix& m, cmatrix& t, cmatrix& u);

// The complex Schur form of a real m: Eigen::RealSchur's quasi-triangular
// form, each 2 × 2 block of a conjugate pair split by a complex rotation
// (the real-to-complex Schur conversion). t and u are NaN when the QR
// iteration did not converge.
bool real_schur_form(const rmatrix& m, cmatrix& t, cmatrix& u);

// EigenSolver's unit eigenvectors of m = u t uᵀ, with t quasi-triangular
// (RealSchur's form) and `values` its eigenvalues as EigenSolver reads them.
[[nodiscard]] cmatrix eigenvectors_of_real_schur_form(rmatrix t, rmatrix u, const cvector& values);

// Rows are the left eigenvectors scaled so that y_i x_i = 1: X⁻¹. Not finite
// when x is singular (a defective spectrum).
[[nodiscard]] cmatrix left_eigenvectors(const cmatrix& x);

}  // namespace formation::core::detail
