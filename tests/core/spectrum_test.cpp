// The eigenvalues of diag(d)·A and A·diag(d) from the scaled similar
// matrices of spectrum.hpp (docs/stabilizers.md §9), against an eigen-solver
// the code under test does not use: Eigen's EigenSolver in long double
// (ε ≈ 1.1e-19) for the ill-conditioned case, the test support's complex
// Schur form elsewhere.
#include "formation/core/spectrum.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

#include "formation/core/quality.hpp"
#include "formation/core/transform.hpp"
#include "formation/core/verification.hpp"
#include "level_candidate.hpp"
#include "support/spectrum_match.hpp"
#include "support/test_support.hpp"

namespace {

namespace fc = formation::core;
using formation::test::random_cmatrix;
using formation::test::random_cvector;
using formation::test::reference_eigenvalues;

using long_matrix = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;

// min Re λ and max |λ| of diag(d)·A for real d and A, solved in long double.
struct extremes {
  double min_real_part = 0.0;
  double max_modulus = 0.0;
};

extremes long_double_extremes(const fc::rvector& d, const fc::rmatrix& a) {
  const long_matrix m = d.cast<long double>().asDiagonal() * a.cast<long double>();
  const Eigen::EigenSolver<long_matrix> solver(m, false);
  const auto& lambda = solver.eigenvalues();
  extremes out{std::numeric_limits<double>::infinity(), 0.0};
  for (Eigen::Index i = 0; i < lambda.size(); ++i) {
    out.min_real_part = std::min(out.min_real_part, static_cast<double>(lambda(i).real()));
    out.max_modulus = std::max(out.max_modulus, static_cast<double>(std::abs(lambda(i))));
  }
  return out;
}

// The level D of the paper's Jacobi chain at n = 100 spans five decades,
// and its slow level's eigenvalues are ill-conditioned. On this machine the
// plain solve of diag(d)·A puts min Re λ 11 % off (0.0769 for 0.0862); the
// scaled forms land within 6e-15 and 2.5e-4 of it. The tolerance, 1e-3,
// is the error bound the scaled forms' conditioning allows, not their luck.
TEST(ScaledSpectra, ResolveTheSlowLevelOfAJacobiChainsLevelD) {
  const int n = 100;
  const fc::transform t = fc::transform::jacobi(n);
  const fc::cmatrix& a = t.inverse();
  const auto level = fc::detail::level_candidate(a, {});
  ASSERT_TRUE(level.has_value());
  const double span = level->d.cwiseAbs().maxCoeff() / level->d.cwiseAbs().minCoeff();
  ASSERT_GT(span, 1e4);
  const extremes reference = long_double_extremes(level->d.real(), a.real());
  ASSERT_GT(reference.min_real_part, 0.0);

  const fc::cvector rows = fc::eigenvalues_of_scaled_rows(level->d, a);
  const fc::cvector columns = fc::eigenvalues_of_scaled_columns(a, level->d);
  for (const fc::cvector* lambda : {&rows, &columns}) {
    SCOPED_TRACE(lambda == &rows ? "diag(d)·A" : "A·diag(d)");
    ASSERT_EQ(lambda->size(), n);
    EXPECT_NEAR(lambda->real().minCoeff(), reference.min_real_part, 1e-3 * reference.min_real_part);
    EXPECT_NEAR(lambda->cwiseAbs().maxCoeff(), reference.max_modulus, 1e-9 * reference.max_modulus);
  }

  // What a user reads: the verification's rate and ratio, and the loop's own spectrum.
  const fc::single_verification v = fc::verify_single(a, level->d);
  EXPECT_TRUE(v.stable);
  EXPECT_NEAR(v.min_real_part, reference.min_real_part, 1e-3 * reference.min_real_part);
  EXPECT_NEAR(v.eigenvalue_ratio, reference.min_real_part / reference.max_modulus,
              1e-3 * reference.min_real_part / reference.max_modulus);
  EXPECT_NEAR(-v.closed_loop_eigenvalues.real().maxCoeff(), reference.min_real_part,
              1e-3 * reference.min_real_part);
  // And the quality report's decay rate, min Re eig(Φ⁻¹D).
  const fc::quality_report q = fc::assess_single(a, level->d);
  EXPECT_NEAR(q.decay_rate, reference.min_real_part, 1e-3 * reference.min_real_part);
}

// Well-conditioned dense cases: the scaled forms have the product's spectrum.
TEST(ScaledSpectra, PropertyDenseProductsKeepTheirSpectra) {
  std::mt19937_64 rng(2718);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 2 + trial % 9;
    SCOPED_TRACE("trial " + std::to_string(trial));
    const Eigen::MatrixXcd a = random_cmatrix(rng, n, n);
    Eigen::VectorXcd d = random_cvector(rng, n);
    for (int i = 0; i < n; ++i) d(i) *= std::pow(10.0, (trial % 4) * (i % 3) - 2.0);
    const double tol = 1e-9 * (d.asDiagonal() * a).norm();
    EXPECT_SPECTRA_NEAR(fc::eigenvalues_of_scaled_rows(d, a),
                        reference_eigenvalues(d.asDiagonal() * a), tol);
    EXPECT_SPECTRA_NEAR(fc::eigenvalues_of_scaled_columns(a, d),
                        reference_eigenvalues(a * d.asDiagonal()), tol);
  }
}

// A zero d_i makes the product singular; the similarity keeps that eigenvalue.
TEST(ScaledSpectra, AZeroEntryOfDGivesAZeroEigenvalue) {
  fc::cmatrix a(3, 3);
  a << 2.0, 1.0, 0.5, -1.0, 3.0, 1.0, 0.25, 0.5, 4.0;
  fc::cvector d(3);
  d << 1.0, 0.0, -2.0;
  const fc::cmatrix product = d.asDiagonal() * a;
  EXPECT_SPECTRA_NEAR(fc::eigenvalues_of_scaled_rows(d, a), reference_eigenvalues(product), 1e-13);
  EXPECT_NEAR(fc::eigenvalues_of_scaled_rows(d, a).cwiseAbs().minCoeff(), 0.0, 1e-13);
  EXPECT_SPECTRA_NEAR(fc::eigenvalues_of_scaled_columns(a, d),
                      reference_eigenvalues(fc::cmatrix(a * d.asDiagonal())), 1e-13);
}

}  // namespace
