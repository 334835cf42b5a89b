#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <limits>
#include <utility>

#include "eigen_kernels.hpp"

// The complex solvers are Eigen's ComplexEigenSolver taken apart: the same
// Householder reduction to Hessenberg form, ComplexSchur from that form, and
// the same back substitution and sorting, so that every eigenvalue and
// eigenvector is equal, bit for bit, to ComplexEigenSolver's
// (tests/core/eigen_kernels_test.cpp). One step is written out. GCC 12 at
// -O3 on the x86-64 baseline compiles the right-hand rank-one update of
// Eigen's HessenbergDecomposition with a store and reload of its scalar on
// every element, a store-forwarding stall, which made that update take a
// quarter of a polished complex stabilizer search. The loop below does the
// same arithmetic without the stall: the reduction of a 40 × 40 matrix takes
// 73 µs instead of 280 µs (docs/performance.md).

namespace formation::core::detail {
namespace {

// right −= lhs · essentialᴴ, element by element in the order and with the
// rounding of Eigen's outer-product kernel.
void subtract_outer_product(Eigen::Ref<cmatrix> right, const cvector& lhs,
                            const Eigen::Ref<const cvector>& essential) {
  const Eigen::Index rows = right.rows();
  const complex* l = lhs.data();
  for (Eigen::Index j = 0; j < right.cols(); ++j) {
    const complex s = std::conj(essential(j));
    complex* column = right.col(j).data();
    for (Eigen::Index i = 0; i < rows; ++i) {
      const double re = s.real() * l[i].real() - s.imag() * l[i].imag();
      const double im = s.real() * l[i].imag() + s.imag() * l[i].real();
      column[i] = complex(column[i].real() - re, column[i].imag() - im);
    }
  }
}

// Eigen's HessenbergDecomposition::_compute step for step: `a` becomes the
// packed form (H on and above the subdiagonal, the Householder vectors
// below it) and `coefficients` the reflectors' h.
void reduce_to_hessenberg(cmatrix& a, cvector& coefficients) {
  const Eigen::Index n = a.rows();
  coefficients.resize(std::max<Eigen::Index>(n - 1, 0));
  cvector workspace(n);
  cvector product(n);
  cvector scaled(n);
  for (Eigen::Index i = 0; i + 1 < n; ++i) {
    const Eigen::Index remaining = n - i - 1;
    double beta = 0.0;
    complex h;
    a.col(i).tail(remaining).makeHouseholderInPlace(h, beta);
    a.col(i).coeffRef(i + 1) = beta;
    coefficients(i) = h;
    const auto essential = a.col(i).tail(remaining - 1);
    // A = H A
    a.bottomRightCorner(remaining, remaining)
        .applyHouseholderOnTheLeft(essential, h, &workspace.coeffRef(0));
    // A = A Hᴴ, as MatrixBase::applyHouseholderOnTheRight with τ = conj(h).
    const complex tau = std::conj(h);
    auto block = a.rightCols(remaining);
    if (remaining == 1) {
      block *= complex(1.0) - tau;
      continue;
    }
    if (tau == complex(0.0)) continue;
    auto right = block.rightCols(remaining - 1);
    Eigen::Map<cvector> tmp(product.data(), n);
    tmp.noalias() = right * essential;
    tmp += block.col(0);
    block.col(0) -= tau * tmp;
    scaled = tau * tmp;
    subtract_outer_product(right, scaled, essential);
  }
}

// The Hessenberg matrix of a packed form (HessenbergDecomposition::matrixH).
cmatrix hessenberg_part(const cmatrix& packed) {
  cmatrix h = packed;
  const Eigen::Index n = h.rows();
  if (n > 2) h.bottomLeftCorner(n - 2, n - 2).triangularView<Eigen::Lower>().setZero();
  return h;
}

// ComplexEigenSolver::sortEigenvalues: ascending modulus, by selection.
void sort_by_modulus(cvector& values, cmatrix* vectors) {
  const Eigen::Index n = values.size();
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::Index k = 0;
    values.cwiseAbs().tail(n - i).minCoeff(&k);
    if (k == 0) continue;
    k += i;
    std::swap(values[k], values[i]);
    if (vectors != nullptr) vectors->col(i).swap(vectors->col(k));
  }
}

// ComplexEigenSolver::doComputeEigenvectors: X unit upper triangular with
// T X = X diag(T), then V = U X with unit columns.
cmatrix schur_eigenvectors(const cmatrix& t, const cmatrix& u) {
  const Eigen::Index n = t.rows();
  const double matrix_norm = std::max(t.norm(), std::numeric_limits<double>::min());
  cmatrix x = cmatrix::Zero(n, n);
  for (Eigen::Index k = n - 1; k >= 0; --k) {
    x(k, k) = complex(1.0, 0.0);
    for (Eigen::Index i = k - 1; i >= 0; --i) {
      x(i, k) = -t(i, k);
      if (k - i - 1 > 0) {
        x(i, k) -=
            (t.row(i).segment(i + 1, k - i - 1) * x.col(k).segment(i + 1, k - i - 1)).value();
      }
      complex z = t(i, i) - t(k, k);
      // Equal eigenvalues: Eigen divides by a small real value instead.
      if (z == complex(0.0)) z.real(std::numeric_limits<double>::epsilon() * matrix_norm);
      x(i, k) = x(i, k) / z;
    }
  }
  cmatrix v(n, n);
  v.noalias() = u * x;
  for (Eigen::Index k = 0; k < n; ++k) v.col(k).normalize();
  return v;
}

// The complex Schur form of m, with its unitary factor when `with_u`; false
// when the QR iteration did not converge.
bool complex_schur(const cmatrix& m, bool with_u, Eigen::ComplexSchur<cmatrix>& schur) {
  const Eigen::Index n = m.rows();
  cmatrix packed = m;
  cvector coefficients;
  reduce_to_hessenberg(packed, coefficients);
  cmatrix q;
  if (with_u) {
    q = Eigen::HouseholderSequence<cmatrix, cvector>(packed, coefficients.conjugate())
            .setLength(n - 1)
            .setShift(1);
  }
  schur.computeFromHessenberg(hessenberg_part(packed), q, with_u);
  return schur.info() == Eigen::Success;
}

}  // namespace

cvector kernels<complex>::eigenvalues(const matrix& m) {
  if (m.rows() <= 1) return m.diagonal();
  Eigen::ComplexSchur<cmatrix> schur(m.rows());
  if (!complex_schur(m, false, schur)) {
    return cvector::Constant(m.rows(), std::numeric_limits<double>::quiet_NaN());
  }
  cvector values = schur.matrixT().diagonal();
  sort_by_modulus(values, nullptr);
  return values;
}

void kernels<complex>::eigen_decomposition(const matrix& m, cvector& values, cmatrix& x) {
  if (m.rows() <= 1) {
    values = m.diagonal();
    x = cmatrix::Identity(m.rows(), m.rows());
    return;
  }
  Eigen::ComplexSchur<cmatrix> schur(m.rows());
  if (!complex_schur(m, true, schur)) {
    values = cvector::Constant(m.rows(), std::numeric_limits<double>::quiet_NaN());
    x = cmatrix::Constant(m.rows(), m.rows(), std::numeric_limits<double>::quiet_NaN());
    return;
  }
  values = schur.matrixT().diagonal();
  x = schur_eigenvectors(schur.matrixT(), schur.matrixU());
  sort_by_modulus(values, &x);
}

bool complex_schur_form(const cmatrix& m, cmatrix& t, cmatrix& u) {
  if (m.rows() <= 1) {  // ComplexSchur::compute's 1 × 1 case
    t = m;
    u = cmatrix::Identity(m.rows(), m.rows());
    return true;
  }
  if (is_real(m)) return real_schur_form(m.real(), t, u);
  Eigen::ComplexSchur<cmatrix> schur(m.rows());
  const bool converged = complex_schur(m, true, schur);
  t = schur.matrixT();
  u = schur.matrixU();
  return converged;
}

cmatrix left_eigenvectors(const cmatrix& x) { return Eigen::PartialPivLU<cmatrix>(x).inverse(); }

}  // namespace formation::core::detail
