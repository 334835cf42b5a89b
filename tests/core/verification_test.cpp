// verify_single(): the eigenvalues of D Φ⁻¹ and of the closed loop −Φ⁻¹D,
// checked against spectra known in closed form (docs/mathematics.md §2).
#include "formation/core/verification.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <random>

#include "formation/core/transform.hpp"
#include "support/matrix_near.hpp"
#include "support/spectrum_match.hpp"
#include "support/test_support.hpp"

namespace {

using namespace formation::core;
using namespace formation::test;

// An upper-triangular A with the given diagonal and random entries above it.
// For any diagonal D, DA is upper triangular with diagonal d_i a_ii, so its
// eigenvalues are exactly d_i a_ii.
Eigen::MatrixXcd upper_triangular(std::mt19937_64& rng, const Eigen::VectorXcd& diagonal) {
  const Eigen::Index n = diagonal.size();
  Eigen::MatrixXcd a = Eigen::MatrixXcd::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    a(i, i) = diagonal(i);
    for (Eigen::Index j = i + 1; j < n; ++j) a(i, j) = 0.5 * random_complex(rng);
  }
  return a;
}

TEST(VerifySingle, HandMadeRealCaseHasTheClosedFormSpectrum) {
  // A = [[2, 5], [0, −1]], D = diag(1, −3): DA = [[2, 5], [0, 3]], so the
  // eigenvalues are 2 and 3, min Re = 2, max |λ| = 3, ρ = 2/3.
  Eigen::MatrixXcd a(2, 2);
  a << 2.0, 5.0, 0.0, -1.0;
  Eigen::VectorXcd d(2);
  d << 1.0, -3.0;
  const single_verification v = verify_single(a, d);
  EXPECT_TRUE(v.stable);
  Eigen::VectorXcd expected(2);
  expected << 2.0, 3.0;
  EXPECT_SPECTRA_NEAR(v.eigenvalues, expected, 1e-13);
  EXPECT_NEAR(v.min_real_part, 2.0, 1e-13);
  EXPECT_NEAR(v.eigenvalue_ratio, 2.0 / 3.0, 1e-13);
  EXPECT_SPECTRA_NEAR(v.closed_loop_eigenvalues, (-expected).eval(), 1e-13);
}

TEST(VerifySingle, StableComplexTriangularCaseWithPrescribedEigenvalues) {
  std::mt19937_64 rng(314);
  for (int n : {2, 4, 7}) {
    for (int trial = 0; trial < 5; ++trial) {
      Eigen::VectorXcd diagonal(n);
      Eigen::VectorXcd target(n);  // the eigenvalues we want for DA
      for (Eigen::Index i = 0; i < n; ++i) {
        diagonal(i) = std::polar(uniform(rng, 0.5, 2.0), uniform(rng, -3.1, 3.1));
        // Distinct targets: real parts spaced apart, all positive.
        target(i) =
            cplx(0.5 + static_cast<double>(i) + uniform(rng, 0.0, 0.4), uniform(rng, -2.0, 2.0));
      }
      const Eigen::MatrixXcd a = upper_triangular(rng, diagonal);
      const Eigen::VectorXcd d = target.cwiseQuotient(diagonal);  // d_i a_ii = target_i
      const single_verification v = verify_single(a, d);
      EXPECT_TRUE(v.stable);
      EXPECT_SPECTRA_NEAR(v.eigenvalues, target, 1e-10);
      EXPECT_SPECTRA_NEAR(v.closed_loop_eigenvalues, (-target).eval(), 1e-10);
      const double min_re = target.real().minCoeff();
      const double max_abs = target.cwiseAbs().maxCoeff();
      EXPECT_NEAR(v.min_real_part, min_re, 1e-10);
      EXPECT_NEAR(v.eigenvalue_ratio, min_re / max_abs, 1e-10);
    }
  }
}

TEST(VerifySingle, OneEigenvalueInTheLeftHalfPlaneIsUnstable) {
  std::mt19937_64 rng(2718);
  Eigen::VectorXcd diagonal(4);
  diagonal << cplx(1.0, 1.0), cplx(-2.0, 0.0), cplx(0.0, 1.5), cplx(0.7, -0.3);
  Eigen::VectorXcd target(4);
  target << cplx(1.0, 0.5), cplx(2.0, -1.0), cplx(-0.25, 3.0), cplx(4.0, 0.0);
  const Eigen::MatrixXcd a = upper_triangular(rng, diagonal);
  const single_verification v = verify_single(a, target.cwiseQuotient(diagonal));
  EXPECT_FALSE(v.stable);
  EXPECT_NEAR(v.min_real_part, -0.25, 1e-12);
  EXPECT_NEAR(v.eigenvalue_ratio, -0.25 / 4.0, 1e-12);  // max |λ| = 4
  EXPECT_SPECTRA_NEAR(v.eigenvalues, target, 1e-12);
  EXPECT_SPECTRA_NEAR(v.closed_loop_eigenvalues, (-target).eval(), 1e-12);
}

TEST(VerifySingle, EigenvalueOnTheImaginaryAxisIsNotStable) {
  // A = I, D = diag(1, i): eigenvalues 1 and i; Re i = 0 is not > 0.
  const Eigen::MatrixXcd a = Eigen::MatrixXcd::Identity(2, 2);
  Eigen::VectorXcd d(2);
  d << cplx(1.0, 0.0), cplx(0.0, 1.0);
  const single_verification v = verify_single(a, d);
  EXPECT_FALSE(v.stable);
  EXPECT_NEAR(v.min_real_part, 0.0, 1e-15);
}

TEST(VerifySingle, ClosedLoopEigenvaluesAreTheNegatives) {
  // eig(−Φ⁻¹D) = −eig(Φ⁻¹D) = −eig(DΦ⁻¹); the implementation computes them
  // separately, so this is a real consistency check on dense matrices.
  std::mt19937_64 rng(1618);
  for (int n : {3, 6, 10}) {
    const Eigen::MatrixXcd a = random_cmatrix(rng, n, n);
    const Eigen::VectorXcd d = random_cvector(rng, n);
    const single_verification v = verify_single(a, d);
    EXPECT_SPECTRA_NEAR(v.closed_loop_eigenvalues, (-v.eigenvalues).eval(), 1e-9);
    const Eigen::MatrixXcd da = d.asDiagonal() * a;
    EXPECT_SPECTRA_NEAR(v.eigenvalues, reference_eigenvalues(da), 1e-9);
    EXPECT_NEAR(v.min_real_part, reference_eigenvalues(da).real().minCoeff(), 1e-9);
    EXPECT_EQ(v.stable, reference_eigenvalues(da).real().minCoeff() > 1e-9);
  }
}

TEST(VerifySingle, ThePapersPrintedDDoesNotStabilizeItsHexagon) {
  // The paper (after eq (phi)) claims this D makes every eigenvalue of DΦ⁻¹
  // have positive real part. It does not: computed outside the code under
  // test with numpy.linalg.eigvals(D Φ⁻¹) (and re-checked below with Eigen's
  // ComplexEigenSolver), two eigenvalues have negative real part,
  // ≈ −3.28217+1.77164i and ≈ −1.67934−1.13008i.
  Eigen::VectorXcd d(6);
  d << cplx(-1.4140, -1.4140), cplx(-2.4498, 2.4498), cplx(-4.6189, -2.3095), cplx(-3.7244, 1.8622),
      cplx(0.0, -1.6117), cplx(0.0340, 0.0);
  const transform t = transform::paper_hexagon();
  const single_verification v = verify_single(t.inverse(), d);
  EXPECT_FALSE(v.stable);
  EXPECT_NEAR(v.min_real_part, -3.28217, 1e-4);
  const auto negatives = (v.eigenvalues.real().array() < 0.0).count();
  EXPECT_EQ(negatives, 2);
  Eigen::VectorXcd expected_negative(2);
  expected_negative << cplx(-3.28217, 1.77164), cplx(-1.67934, -1.13008);
  Eigen::VectorXcd found(2);
  Eigen::Index k = 0;
  for (Eigen::Index i = 0; i < v.eigenvalues.size() && k < 2; ++i)
    if (v.eigenvalues(i).real() < 0.0) found(k++) = v.eigenvalues(i);
  EXPECT_SPECTRA_NEAR(found, expected_negative, 1e-4);
  const Eigen::MatrixXcd da = d.asDiagonal() * t.inverse();
  EXPECT_SPECTRA_NEAR(v.eigenvalues, reference_eigenvalues(da), 1e-10);
}

}  // namespace

namespace {

using formation::core::certify_right_half_plane;

// For M = diag(λ) the Lyapunov equation MᴴP + PM = 2I has the solution
// P = diag(1/Re λ_i), by hand: (conj λ_i + λ_i) P_ii = 2.
TEST(LyapunovCertificate, DiagonalStableMatrixHasTheHandSolution) {
  Eigen::VectorXcd lambda(4);
  lambda << std::complex<double>(1.0, 2.0), std::complex<double>(0.5, -1.0), 3.0,
      std::complex<double>(0.25, 0.0);
  const auto c = certify_right_half_plane(lambda.asDiagonal());
  EXPECT_TRUE(c.certified);
  const double expected_norm = std::sqrt(1.0 + 4.0 + 1.0 / 9.0 + 16.0);
  EXPECT_NEAR(c.p_norm, expected_norm, 1e-12);
  EXPECT_LT(c.residual, 1e-12);
}

TEST(LyapunovCertificate, AnEigenvalueInTheLeftHalfPlaneIsNeverCertified) {
  std::mt19937_64 rng(31);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Index n = 2 + trial % 8;
    // upper-triangular: the eigenvalues are the diagonal, one of them with Re < 0
    Eigen::MatrixXcd m = formation::test::random_cmatrix(rng, n, n).triangularView<Eigen::Upper>();
    for (Eigen::Index i = 0; i < n; ++i) {
      m(i, i) = std::complex<double>(0.1 + std::abs(m(i, i).real()), m(i, i).imag());
    }
    m(trial % n, trial % n) = std::complex<double>(-0.01, 0.3);
    const Eigen::MatrixXcd q =
        formation::test::random_cmatrix(rng, n, n).householderQr().householderQ();
    EXPECT_FALSE(certify_right_half_plane(q * m * q.adjoint()).certified) << "trial " << trial;
  }
}

TEST(LyapunovCertificate, CertifiesWhatTheSpectrumSaysForRandomStableMatrices) {
  std::mt19937_64 rng(37);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Index n = 2 + trial % 10;
    Eigen::MatrixXcd m = formation::test::random_cmatrix(rng, n, n);
    // shift so that min Re λ = 0.5, by an independent eigenvalue computation
    const double low = formation::test::reference_eigenvalues(m).real().minCoeff();
    m += Eigen::MatrixXcd::Identity(n, n) * (0.5 - low);
    EXPECT_TRUE(certify_right_half_plane(m).certified) << "trial " << trial;
  }
}

// P = Q diag(1, …, 1, δ) Qᴴ, Q a random unitary, n = 24: its smallest
// eigenvalue is δ by construction. Rump's shift for n = 24 is about
// 52·u·tr P ≈ 1.4e-13, so δ = 1e-15 is not proved (although a plain
// Cholesky of P usually succeeds) and δ = 1e-9 is.
TEST(PositiveDefiniteness, IsProvedOnlyWhenTheSmallestEigenvalueExceedsRumpsShift) {
  std::mt19937_64 rng(41);
  const Eigen::Index n = 24;
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::MatrixXcd q =
        formation::test::random_cmatrix(rng, n, n).householderQr().householderQ();
    for (const auto& [delta, proved] : {std::pair{1e-15, false}, std::pair{1e-9, true}}) {
      Eigen::VectorXcd diagonal = Eigen::VectorXcd::Ones(n);
      diagonal(n - 1) = delta;
      Eigen::MatrixXcd p = q * diagonal.asDiagonal() * q.adjoint();
      p = (0.5 * (p + p.adjoint())).eval();
      const auto shift = formation::core::prove_positive_definite(p);
      EXPECT_EQ(shift.has_value(), proved) << "trial " << trial << ", delta " << delta;
      if (shift) {
        const double u = 0.5 * std::numeric_limits<double>::epsilon();
        const double trace = static_cast<double>(n - 1) + delta;
        EXPECT_GT(*shift, 52.0 * u * trace);  // at least γ·tr P
        EXPECT_LT(*shift, 60.0 * u * trace);
      }
    }
  }
  // A negative definite or indefinite matrix is never proved.
  EXPECT_FALSE(formation::core::prove_positive_definite(-Eigen::MatrixXcd::Identity(3, 3)));
  Eigen::MatrixXcd indefinite = Eigen::MatrixXcd::Identity(3, 3);
  indefinite(1, 1) = -1e-3;
  EXPECT_FALSE(formation::core::prove_positive_definite(indefinite));
}

}  // namespace
