// The eigen-solvers of core/src/eigen_kernels_{complex,real}.cpp: equal bit
// for bit to Eigen's ComplexEigenSolver and EigenSolver, whose steps they
// repeat with less work, and right on spectra known by construction.
#include "eigen_kernels.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <cmath>
#include <random>

#include "formation/core/transform.hpp"
#include "support/matrix_near.hpp"
#include "support/spectrum_match.hpp"
#include "support/test_support.hpp"

namespace {

namespace fc = formation::core;
namespace fd = formation::core::detail;
using complex_kernels = fd::kernels<fc::complex>;
using real_kernels = fd::kernels<double>;
using formation::test::random_cmatrix;

// Random matrices of sizes 1 … 48 of three kinds: uniform entries, a
// Hermitian positive semidefinite product, and rows scaled over 24 decades
// (the shape of D A for a stabilizer's D).
std::vector<fc::cmatrix> sample_matrices() {
  std::mt19937_64 rng(20261225);
  std::uniform_real_distribution<double> decades(-12.0, 12.0);
  std::vector<fc::cmatrix> out;
  for (int trial = 0; trial < 144; ++trial) {
    const Eigen::Index n = 1 + trial % 48;
    fc::cmatrix m = random_cmatrix(rng, n, n);
    if (trial % 3 == 1) m = fc::cmatrix(m * m.adjoint());
    if (trial % 3 == 2) {
      for (Eigen::Index i = 0; i < n; ++i) m.row(i) *= std::pow(10.0, decades(rng));
    }
    out.push_back(std::move(m));
  }
  return out;
}

bool bitwise_equal(const fc::cmatrix& a, const fc::cmatrix& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() && (a.array() == b.array()).all();
}

TEST(ComplexKernels, EigenvaluesEqualComplexEigenSolversBitForBit) {
  for (const fc::cmatrix& m : sample_matrices()) {
    const fc::cvector expected =
        Eigen::ComplexEigenSolver<fc::cmatrix>(m, /*computeEigenvectors=*/false).eigenvalues();
    EXPECT_TRUE(bitwise_equal(complex_kernels::eigenvalues(m), expected))
        << "n = " << m.rows() << "\nkernel:\n"
        << complex_kernels::eigenvalues(m).transpose() << "\nEigen:\n"
        << expected.transpose();
  }
}

TEST(ComplexKernels, EigenDecompositionEqualsComplexEigenSolversBitForBit) {
  for (const fc::cmatrix& m : sample_matrices()) {
    const Eigen::ComplexEigenSolver<fc::cmatrix> solver(m, /*computeEigenvectors=*/true);
    fc::cvector values;
    fc::cmatrix vectors;
    complex_kernels::eigen_decomposition(m, values, vectors);
    EXPECT_TRUE(bitwise_equal(values, solver.eigenvalues())) << "n = " << m.rows();
    EXPECT_TRUE(bitwise_equal(vectors, solver.eigenvectors())) << "n = " << m.rows();
  }
}

TEST(ComplexKernels, SchurFormEqualsComplexSchursBitForBit) {
  for (const fc::cmatrix& m : sample_matrices()) {
    const Eigen::ComplexSchur<fc::cmatrix> schur(m);
    fc::cmatrix t;
    fc::cmatrix u;
    EXPECT_TRUE(fd::complex_schur_form(m, t, u));
    EXPECT_TRUE(bitwise_equal(t, schur.matrixT())) << "n = " << m.rows();
    EXPECT_TRUE(bitwise_equal(u, schur.matrixU())) << "n = " << m.rows();
  }
}

// A repeated eigenvalue takes Eigen's branch that divides by ε‖T‖ instead
// of zero; an upper triangular matrix is already in Schur form.
TEST(ComplexKernels, RepeatedEigenvaluesOfATriangularMatrixMatchEigen) {
  fc::cmatrix m = fc::cmatrix::Zero(5, 5);
  m.diagonal() << 2.0, fc::complex(1.0, 1.0), 2.0, 2.0, fc::complex(1.0, 1.0);
  m.triangularView<Eigen::StrictlyUpper>().setConstant(fc::complex(0.5, -0.25));
  const Eigen::ComplexEigenSolver<fc::cmatrix> solver(m, /*computeEigenvectors=*/true);
  fc::cvector values;
  fc::cmatrix vectors;
  complex_kernels::eigen_decomposition(m, values, vectors);
  EXPECT_TRUE(bitwise_equal(values, solver.eigenvalues()));
  EXPECT_TRUE(bitwise_equal(vectors, solver.eigenvectors()));
  EXPECT_TRUE(bitwise_equal(complex_kernels::eigenvalues(m), solver.eigenvalues()));
}

// Q diag(λ) Qᴴ with a random unitary Q has the eigenvalues λ, and its
// decomposition satisfies M X = X Λ with unit columns.
TEST(ComplexKernels, SpectrumOfAUnitarySimilarityIsTheDiagonal) {
  std::mt19937_64 rng(7);
  for (const Eigen::Index n : {2, 9, 40}) {
    const fc::cmatrix q =
        Eigen::HouseholderQR<fc::cmatrix>(random_cmatrix(rng, n, n)).householderQ();
    fc::cvector lambda(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      lambda(i) = fc::complex(1.0 + static_cast<double>(i), 0.5 * std::sin(static_cast<double>(i)));
    }
    const fc::cmatrix m = q * lambda.asDiagonal() * q.adjoint();
    EXPECT_PRED_FORMAT3(formation::test::spectra_near_format, complex_kernels::eigenvalues(m),
                        lambda, 1e-10);
    fc::cvector values;
    fc::cmatrix x;
    complex_kernels::eigen_decomposition(m, values, x);
    EXPECT_PRED_FORMAT3(formation::test::spectra_near_format, values, lambda, 1e-10);
    EXPECT_MATRIX_NEAR(fc::cmatrix(m * x), fc::cmatrix(x * values.asDiagonal()),
                       1e-12 * static_cast<double>(n));
    EXPECT_MATRIX_NEAR(fc::cvector(x.colwise().norm().transpose().cast<fc::complex>()),
                       fc::cvector::Ones(n), 1e-14);
  }
}

// Real matrices of sizes 1 … 80: normal entries, rows scaled over 16
// decades, symmetric products, upper Hessenberg ones; then matrices on which
// the QR iteration needs its exceptional shifts (cyclic permutations), a
// Jordan block, zero, and D A for the paper's Jacobi chain with a random D.
std::vector<fc::rmatrix> real_sample_matrices() {
  std::mt19937_64 rng(20261226);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> decades(-8.0, 8.0);
  std::vector<fc::rmatrix> out;
  for (int trial = 0; trial < 240; ++trial) {
    const Eigen::Index n = 1 + trial % 80;
    fc::rmatrix m(n, n);
    for (Eigen::Index j = 0; j < n; ++j) {
      for (Eigen::Index i = 0; i < n; ++i) m(i, j) = normal(rng);
    }
    if (trial % 4 == 1) {
      for (Eigen::Index i = 0; i < n; ++i) m.row(i) *= std::pow(10.0, decades(rng));
    }
    if (trial % 4 == 2) m = fc::rmatrix(m * m.transpose());
    if (trial % 4 == 3) {  // upper Hessenberg
      m.triangularView<Eigen::StrictlyLower>().setZero();
      m.diagonal(-1).setOnes();
    }
    out.push_back(std::move(m));
  }
  for (Eigen::Index n = 2; n <= 24; ++n) {
    fc::rmatrix cyclic = fc::rmatrix::Zero(n, n);
    for (Eigen::Index i = 0; i < n; ++i) cyclic((i + 1) % n, i) = 1.0;
    out.push_back(cyclic);
    fc::rmatrix jordan = fc::rmatrix::Identity(n, n);
    jordan.diagonal(1).setOnes();
    out.push_back(jordan);
  }
  out.push_back(fc::rmatrix::Zero(7, 7));
  for (const int n : {12, 40, 100}) {
    const fc::rmatrix a = fc::transform::jacobi(n).inverse().real();
    fc::rvector d(n);
    for (Eigen::Index i = 0; i < n; ++i) d(i) = std::pow(10.0, decades(rng) / 4.0);
    out.push_back(fc::rmatrix(d.asDiagonal() * a));
  }
  return out;
}

TEST(RealKernels, EigenvaluesEqualEigenSolversBitForBit) {
  for (const fc::rmatrix& m : real_sample_matrices()) {
    const fc::cvector expected =
        Eigen::EigenSolver<fc::rmatrix>(m, /*computeEigenvectors=*/false).eigenvalues();
    const fc::cvector values = real_kernels::eigenvalues(m);
    EXPECT_TRUE(bitwise_equal(values, expected)) << "n = " << m.rows() << "\nkernel:\n"
                                                 << values.transpose() << "\nEigen:\n"
                                                 << expected.transpose();
  }
}

TEST(RealKernels, EigenDecompositionEqualsEigenSolversBitForBit) {
  for (const fc::rmatrix& m : real_sample_matrices()) {
    const Eigen::EigenSolver<fc::rmatrix> solver(m, /*computeEigenvectors=*/true);
    fc::cvector values;
    fc::cmatrix vectors;
    real_kernels::eigen_decomposition(m, values, vectors);
    EXPECT_TRUE(bitwise_equal(values, solver.eigenvalues())) << "n = " << m.rows();
    EXPECT_TRUE(bitwise_equal(vectors, solver.eigenvectors())) << "n = " << m.rows();
  }
}

// The real Schur form behind complex_schur_form's real path is RealSchur's:
// the diagonal blocks' rotations aside, t and u carry its bits, so a real
// pair's 1 × 1 blocks and every u column outside a 2 × 2 block are equal.
TEST(RealKernels, RealSchurFormEqualsRealSchursBitForBit) {
  for (const fc::rmatrix& m : real_sample_matrices()) {
    const Eigen::Index n = m.rows();
    const Eigen::RealSchur<fc::rmatrix> schur(m, /*computeU=*/true);
    fc::cmatrix t;
    fc::cmatrix u;
    ASSERT_TRUE(fd::real_schur_form(m, t, u)) << "n = " << n;
    for (Eigen::Index k = 0; k < n; ++k) {
      const bool in_pair = (k + 1 < n && schur.matrixT()(k + 1, k) != 0.0) ||
                           (k > 0 && schur.matrixT()(k, k - 1) != 0.0);
      if (in_pair) continue;
      EXPECT_TRUE(bitwise_equal(u.col(k), schur.matrixU().col(k).cast<fc::complex>()))
          << "n = " << n << ", column " << k;
      EXPECT_EQ(t(k, k), fc::complex(schur.matrixT()(k, k))) << "n = " << n << ", row " << k;
    }
  }
}

// Q B Qᵀ with B block diagonal (real eigenvalues and 2 × 2 rotations-and-
// scalings for complex pairs) and a random orthogonal Q.
// A real matrix's complex Schur form: u unitary, t upper triangular,
// u t uᴴ = m, and the diagonal of t the eigenvalues EigenSolver finds.
TEST(RealKernels, ComplexSchurFormOfARealMatrixIsUnitaryAndTriangular) {
  for (const fc::rmatrix& m : real_sample_matrices()) {
    const Eigen::Index n = m.rows();
    fc::cmatrix t;
    fc::cmatrix u;
    ASSERT_TRUE(fd::complex_schur_form(m.cast<fc::complex>(), t, u)) << "n = " << n;
    const double size = std::max(1.0, m.norm());
    const double tol = 1e-13 * static_cast<double>(n) * size;
    EXPECT_EQ(t.triangularView<Eigen::StrictlyLower>().toDenseMatrix().norm(), 0.0) << n;
    EXPECT_MATRIX_NEAR(u.adjoint() * u, fc::cmatrix::Identity(n, n),
                       1e-13 * static_cast<double>(n));
    EXPECT_MATRIX_NEAR(u * t * u.adjoint(), m.cast<fc::complex>(), tol);
    const fc::cvector expected =
        Eigen::EigenSolver<fc::rmatrix>(m, /*computeEigenvectors=*/false).eigenvalues();
    EXPECT_PRED_FORMAT3(formation::test::spectra_near_format, fc::cvector(t.diagonal()), expected,
                        1e-12 * size);
  }
}

TEST(RealKernels, SpectrumOfAnOrthogonalSimilarityIsTheBlocks) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  for (const Eigen::Index pairs : {1, 5, 20}) {
    const Eigen::Index n = 3 * pairs;
    fc::rmatrix b = fc::rmatrix::Zero(n, n);
    fc::cvector lambda(n);
    for (Eigen::Index p = 0; p < pairs; ++p) {
      const double re = 1.0 + static_cast<double>(p);
      const double im = 0.5 + 0.1 * static_cast<double>(p);
      const Eigen::Index i = 3 * p;
      b(i, i) = re;
      b(i, i + 1) = im;
      b(i + 1, i) = -im;
      b(i + 1, i + 1) = re;
      b(i + 2, i + 2) = -re;
      lambda(i) = fc::complex(re, im);
      lambda(i + 1) = fc::complex(re, -im);
      lambda(i + 2) = -re;
    }
    fc::rmatrix g(n, n);
    for (Eigen::Index j = 0; j < n; ++j) {
      for (Eigen::Index i = 0; i < n; ++i) g(i, j) = normal(rng);
    }
    const fc::rmatrix q = Eigen::HouseholderQR<fc::rmatrix>(g).householderQ();
    EXPECT_PRED_FORMAT3(formation::test::spectra_near_format,
                        real_kernels::eigenvalues(fc::rmatrix(q * b * q.transpose())), lambda,
                        1e-10);
  }
}

}  // namespace
