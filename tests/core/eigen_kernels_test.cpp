// The complex eigen-solvers of core/src/eigen_kernels_complex.cpp: equal bit
// for bit to Eigen's ComplexEigenSolver, which they take apart, and right on
// spectra known by construction.
#include "eigen_kernels.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <cmath>
#include <random>

#include "support/matrix_near.hpp"
#include "support/spectrum_match.hpp"
#include "support/test_support.hpp"

namespace {

namespace fc = formation::core;
namespace fd = formation::core::detail;
using complex_kernels = fd::kernels<fc::complex>;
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

}  // namespace
