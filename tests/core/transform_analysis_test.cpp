// analyze(): what a user needs to know about A = Φ⁻¹ before stabilizing it
// (docs/mathematics.md §3). Every expected value is computed here independently: by
// hand, or with Eigen's FullPivLU / JacobiSVD / ComplexEigenSolver.
#include "formation/core/transform_analysis.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <numeric>
#include <optional>
#include <random>
#include <vector>

#include "formation/core/transform.hpp"
#include "support/matrix_near.hpp"
#include "support/spectrum_match.hpp"
#include "support/test_support.hpp"

namespace {

using namespace formation::core;
using namespace formation::test;

// Φ⁻¹ of the paper's eq (phi), by hand: the rows of Φ are mutually orthogonal
// with squared norms 1,1,1,1,3/4,1/6, so Φ⁻¹ = Φᵀ diag(1,1,1,1,4/3,6).
Eigen::MatrixXcd hexagon_inverse_by_hand() {
  const double s = 1.0 / std::sqrt(2.0);
  const double t = 1.0 / 3.0;
  Eigen::MatrixXd a(6, 6);
  a << -s, 0, 0, -0.5, t, 1,  //
      s, 0, 0, -0.5, t, 1,    //
      0, s, 0, 0.5, t, 1,     //
      0, -s, 0, 0.5, t, 1,    //
      0, 0, s, 0, -2 * t, 1,  //
      0, 0, -s, 0, -2 * t, 1;
  return a.cast<cplx>();
}

// Principal submatrix A(π[0..k), π[0..k)).
Eigen::MatrixXcd principal_block(const Eigen::MatrixXcd& a, const std::vector<int>& order,
                                 Eigen::Index k) {
  Eigen::MatrixXcd block(k, k);
  for (Eigen::Index i = 0; i < k; ++i)
    for (Eigen::Index j = 0; j < k; ++j)
      block(i, j) = a(order[static_cast<std::size_t>(i)], order[static_cast<std::size_t>(j)]);
  return block;
}

bool is_permutation_of_range(std::vector<int> order, int n) {
  if (order.size() != static_cast<std::size_t>(n)) return false;
  std::sort(order.begin(), order.end());
  for (int i = 0; i < n; ++i)
    if (order[static_cast<std::size_t>(i)] != i) return false;
  return true;
}

// Checks, independently of analyze(), that every leading principal minor of
// P A Pᵀ along `order` is nonzero (relative to the entry scale), and that the
// reported nested pivots are the ratios of consecutive minors.
void expect_valid_nested_ordering(const Eigen::MatrixXcd& a, const transform_analysis& r) {
  ASSERT_TRUE(r.nested_ordering.has_value());
  const std::vector<int>& order = *r.nested_ordering;
  const int n = static_cast<int>(a.rows());
  ASSERT_TRUE(is_permutation_of_range(order, n));
  ASSERT_EQ(r.nested_pivots.size(), a.rows());
  cplx previous{1.0, 0.0};
  for (Eigen::Index k = 1; k <= a.rows(); ++k) {
    const cplx minor = reference_determinant(principal_block(a, order, k));
    EXPECT_GT(std::abs(minor), 1e-8) << "principal minor " << k << " along the ordering";
    const cplx pivot = minor / previous;
    EXPECT_NEAR(std::abs(r.nested_pivots(k - 1) - pivot), 0.0,
                1e-9 * std::max(1.0, std::abs(pivot)))
        << "nested pivot " << k;
    previous = minor;
  }
}

std::vector<double> random_masses(std::mt19937_64& rng, int n) {
  std::vector<double> m(static_cast<std::size_t>(n));
  for (double& x : m) x = uniform(rng, 0.2, 5.0);
  return m;
}

TEST(TransformAnalysis, InverseTimesMatrixIsIdentity) {
  std::mt19937_64 rng(1);
  std::vector<transform> transforms{
      transform::jacobi(2), transform::jacobi(7, random_masses(rng, 7)), transform::paper_hexagon(),
      transform::from_matrix(random_cmatrix(rng, 5, 5) + 2.0 * Eigen::MatrixXcd::Identity(5, 5))};
  for (const transform& t : transforms) {
    const transform_analysis r = analyze(t);
    const Eigen::MatrixXcd identity = Eigen::MatrixXcd::Identity(t.size(), t.size());
    EXPECT_MATRIX_NEAR((r.inverse * t.matrix()).eval(), identity, 1e-12);
    EXPECT_MATRIX_NEAR((t.matrix() * r.inverse).eval(), identity, 1e-12);
  }
}

TEST(TransformAnalysis, LeadingMinorsAndPivotsOfRandomComplexMatrices) {
  std::mt19937_64 rng(42);
  for (int n : {2, 3, 5, 8}) {
    for (int trial = 0; trial < 4; ++trial) {
      const Eigen::MatrixXcd a = random_cmatrix(rng, n, n);
      const transform_analysis r = analyze_inverse(a);
      ASSERT_EQ(r.leading_minors.size(), n);
      ASSERT_EQ(r.pivots.size(), static_cast<std::size_t>(n));
      ASSERT_EQ(r.minor_vanishes.size(), static_cast<std::size_t>(n));
      cplx previous{1.0, 0.0};  // det A_0 = 1
      for (Eigen::Index k = 1; k <= n; ++k) {
        const cplx expected = reference_determinant(a.topLeftCorner(k, k));
        EXPECT_NEAR(std::abs(r.leading_minors(k - 1) - expected), 0.0,
                    1e-12 * std::max(1.0, std::abs(expected)))
            << "n = " << n << ", minor " << k;
        const std::optional<complex>& pivot = r.pivots[static_cast<std::size_t>(k - 1)];
        ASSERT_TRUE(pivot.has_value()) << "pivot " << k;
        const cplx expected_pivot = expected / previous;
        EXPECT_NEAR(std::abs(*pivot - expected_pivot), 0.0,
                    1e-10 * std::max(1.0, std::abs(expected_pivot)))
            << "n = " << n << ", pivot " << k;
        EXPECT_FALSE(r.minor_vanishes[static_cast<std::size_t>(k - 1)]);
        previous = expected;
      }
      EXPECT_FALSE(r.leading_minors_vanish);
      ASSERT_TRUE(r.nested_ordering.has_value());
      expect_valid_nested_ordering(a, r);
    }
  }
}

TEST(TransformAnalysis, FirstPivotIsTheFirstDiagonalEntry) {
  std::mt19937_64 rng(8);
  const Eigen::MatrixXcd a = random_cmatrix(rng, 4, 4);
  const transform_analysis r = analyze_inverse(a);
  ASSERT_TRUE(r.pivots[0].has_value());
  EXPECT_NEAR(std::abs(*r.pivots[0] - a(0, 0)), 0.0, 1e-15);
}

TEST(TransformAnalysis, PaperHexagonInverseHasVanishingLeadingMinors) {
  const Eigen::MatrixXcd a = hexagon_inverse_by_hand();
  // By hand: A_2 has a zero second column and A_3, A_4 a zero third column,
  // so det A_2 = det A_3 = det A_4 = 0; det A_1 = −1/√2. Confirmed here with
  // an independent determinant.
  for (Eigen::Index k : {2, 3, 4})
    EXPECT_LT(std::abs(reference_determinant(a.topLeftCorner(k, k))), 1e-15) << "k = " << k;
  for (Eigen::Index k : {1, 5, 6})
    EXPECT_GT(std::abs(reference_determinant(a.topLeftCorner(k, k))), 0.1) << "k = " << k;

  const transform_analysis r = analyze(transform::paper_hexagon());
  EXPECT_MATRIX_NEAR(r.inverse, a, 1e-14);
  const std::vector<bool> expected_vanishes{false, true, true, true, false, false};
  EXPECT_EQ(r.minor_vanishes, expected_vanishes);
  EXPECT_TRUE(r.leading_minors_vanish);
  for (Eigen::Index k = 1; k <= 6; ++k) {
    const cplx expected = reference_determinant(a.topLeftCorner(k, k));
    EXPECT_NEAR(std::abs(r.leading_minors(k - 1) - expected), 0.0, 1e-13) << "minor " << k;
  }
  EXPECT_NEAR(std::abs(r.leading_minors(0) - cplx(-1.0 / std::sqrt(2.0), 0.0)), 0.0, 1e-15);
  // Pivots are undefined exactly where the previous minor vanishes: s_3, s_4, s_5.
  EXPECT_TRUE(r.pivots[0].has_value());
  EXPECT_TRUE(r.pivots[1].has_value());  // det A_2 / det A_1 = 0
  EXPECT_FALSE(r.pivots[2].has_value());
  EXPECT_FALSE(r.pivots[3].has_value());
  EXPECT_FALSE(r.pivots[4].has_value());
  EXPECT_TRUE(r.pivots[5].has_value());
  if (r.pivots[1].has_value()) {
    EXPECT_LT(std::abs(*r.pivots[1]), 1e-13);
  }
  // Yet some ordering has a nested sequence of nonzero principal minors.
  ASSERT_TRUE(r.nested_ordering.has_value());
  EXPECT_NE(*r.nested_ordering, std::vector<int>({0, 1, 2, 3, 4, 5}));
  expect_valid_nested_ordering(a, r);
}

TEST(TransformAnalysis, JacobiNaturalOrderWorks) {
  std::mt19937_64 rng(77);
  for (int n : {2, 4, 6, 12}) {
    for (const transform& t : {transform::jacobi(n), transform::jacobi(n, random_masses(rng, n))}) {
      const transform_analysis r = analyze(t);
      EXPECT_FALSE(r.leading_minors_vanish);
      ASSERT_TRUE(r.nested_ordering.has_value());
      std::vector<int> identity(static_cast<std::size_t>(n));
      std::iota(identity.begin(), identity.end(), 0);
      EXPECT_EQ(*r.nested_ordering, identity);
      expect_valid_nested_ordering(t.inverse(), r);
    }
  }
}

TEST(TransformAnalysis, PermutationMatrixHasNoNestedOrdering) {
  // [[0,1],[1,0]]: both 1×1 principal minors are 0, so no ordering starts.
  Eigen::MatrixXcd a(2, 2);
  a << 0.0, 1.0, 1.0, 0.0;
  const transform_analysis r = analyze_inverse(a);
  EXPECT_FALSE(r.nested_ordering.has_value());
  EXPECT_TRUE(r.leading_minors_vanish);
  EXPECT_EQ(r.minor_vanishes, std::vector<bool>({true, false}));
  EXPECT_NEAR(std::abs(r.leading_minors(0)), 0.0, 1e-15);
  EXPECT_NEAR(std::abs(r.leading_minors(1) - cplx(-1.0, 0.0)), 0.0, 1e-15);
  ASSERT_TRUE(r.pivots[0].has_value());  // det A_1 / det A_0 = 0 / 1
  EXPECT_NEAR(std::abs(*r.pivots[0]), 0.0, 1e-15);
  EXPECT_FALSE(r.pivots[1].has_value());  // det A_1 = 0
}

TEST(TransformAnalysis, PermutedOrderingRescuesAZeroFirstEntry) {
  // a_11 = 0, but starting from index 1: det[[1,1],[1,0]] = −1, det A = −1.
  Eigen::MatrixXcd a(3, 3);
  a << 0, 1, 0,  //
      1, 1, 0,   //
      0, 0, 1;
  const transform_analysis r = analyze_inverse(a);
  EXPECT_TRUE(r.leading_minors_vanish);
  expect_valid_nested_ordering(a, r);
}

TEST(TransformAnalysis, JacobiUnitMassesConditionNumberIsSqrtN) {
  // Φ = diag(1,…,1,1/√n)·Q with Q orthogonal (rows of Φ orthonormal except
  // the last, of norm 1/√n), so the singular values are 1 and 1/√n.
  for (int n : {2, 3, 6, 20, 50}) {
    const transform t = transform::jacobi(n);
    const double expected = std::sqrt(static_cast<double>(n));
    EXPECT_NEAR(analyze(t).condition_number, expected, 1e-10 * expected) << "n = " << n;
    EXPECT_NEAR(t.condition_number(), expected, 1e-10 * expected) << "n = " << n;
  }
}

TEST(TransformAnalysis, ConditionNumberAgreesWithAnIndependentSvd) {
  std::mt19937_64 rng(13);
  for (int n : {3, 7}) {
    const Eigen::MatrixXcd phi = random_cmatrix(rng, n, n) + Eigen::MatrixXcd::Identity(n, n);
    const Eigen::VectorXd sv = Eigen::JacobiSVD<Eigen::MatrixXcd>(phi).singularValues();
    const double expected = sv(0) / sv(sv.size() - 1);
    const transform t = transform::from_matrix(phi);
    EXPECT_NEAR(analyze(t).condition_number, expected, 1e-9 * expected);
    // cond(Φ⁻¹) = cond(Φ)
    EXPECT_NEAR(analyze_inverse(t.inverse()).condition_number, expected, 1e-8 * expected);
  }
}

TEST(TransformAnalysis, InverseEigenvaluesAgreeWithAnIndependentSolver) {
  std::mt19937_64 rng(21);
  std::vector<transform> transforms{
      transform::jacobi(6), transform::jacobi(9, random_masses(rng, 9)), transform::paper_hexagon(),
      transform::from_matrix(random_cmatrix(rng, 6, 6) + 2.0 * Eigen::MatrixXcd::Identity(6, 6))};
  for (const transform& t : transforms) {
    const transform_analysis r = analyze(t);
    EXPECT_SPECTRA_NEAR(r.inverse_eigenvalues, reference_eigenvalues(t.inverse()), 1e-9);
    // And each is a root of det(A − λI), relative to the size of the matrix.
    const double scale = std::pow(t.inverse().norm(), static_cast<double>(t.size()));
    for (Eigen::Index i = 0; i < r.inverse_eigenvalues.size(); ++i) {
      const Eigen::MatrixXcd shifted =
          t.inverse() - r.inverse_eigenvalues(i) * Eigen::MatrixXcd::Identity(t.size(), t.size());
      EXPECT_LT(std::abs(reference_determinant(shifted)), 1e-10 * scale);
    }
  }
  // The hexagon's inverse, by hand: same spectrum.
  EXPECT_SPECTRA_NEAR(analyze(transform::paper_hexagon()).inverse_eigenvalues,
                      reference_eigenvalues(hexagon_inverse_by_hand()), 1e-12);
}

TEST(TransformAnalysis, ZeroPivotToleranceScalesWithTheEntries) {
  EXPECT_GT(zero_pivot_tolerance(1.0, 6), 0.0);
  EXPECT_LT(zero_pivot_tolerance(1.0, 6), 1e-6);
  EXPECT_GT(zero_pivot_tolerance(1e6, 6), zero_pivot_tolerance(1.0, 6));
}

}  // namespace

namespace {

// max over every permutation σ of Σ_k log|A_{σ(k),k}|, by enumeration.
double best_log_product(const Eigen::MatrixXcd& a) {
  std::vector<int> sigma(static_cast<std::size_t>(a.rows()));
  std::iota(sigma.begin(), sigma.end(), 0);
  double best = -std::numeric_limits<double>::infinity();
  do {
    double sum = 0.0;
    for (std::size_t k = 0; k < sigma.size(); ++k) {
      sum += std::log(std::abs(a(sigma[k], static_cast<Eigen::Index>(k))));
    }
    best = std::max(best, sum);
  } while (std::next_permutation(sigma.begin(), sigma.end()));
  return best;
}

}  // namespace

// The analysis reports the matched pairing: a permutation whose diagonal
// product is the largest over all n! of them, and the given one's beside it.
TEST(TransformAnalysis, ReportsTheMatchedPairingAndItsDiagonal) {
  std::mt19937_64 rng(20261219);
  for (int n = 2; n <= 6; ++n) {
    const Eigen::MatrixXcd a = random_cmatrix(rng, n, n);
    const transform_analysis an = analyze_inverse(a);
    std::vector<int> sorted = an.matched_pairing;
    std::sort(sorted.begin(), sorted.end());
    std::vector<int> identity(static_cast<std::size_t>(n));
    std::iota(identity.begin(), identity.end(), 0);
    ASSERT_EQ(sorted, identity) << "n = " << n;
    const double best = best_log_product(a);
    EXPECT_NEAR(an.matched_diagonal.log_product, best, 1e-12 * std::max(1.0, std::abs(best)));
    double given = 0.0, smallest = std::numeric_limits<double>::infinity();
    for (int k = 0; k < n; ++k) {
      given += std::log(std::abs(a(k, k)));
      smallest = std::min(smallest, std::abs(a(k, k)));
    }
    EXPECT_NEAR(an.given_diagonal.log_product, given, 1e-12 * std::max(1.0, std::abs(given)));
    EXPECT_NEAR(an.given_diagonal.smallest_relative, smallest / a.cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_GE(an.matched_diagonal.log_product, an.given_diagonal.log_product - 1e-12);
  }
}

// Φ⁻¹ = [[0, 1], [1, 0]]: the given diagonal is zero, the matched one is not.
TEST(TransformAnalysis, AZeroDiagonalIsWhatTheMatchedPairingAvoids) {
  Eigen::MatrixXcd a(2, 2);
  a << 0.0, 1.0, 1.0, 0.0;
  const transform_analysis an = analyze_inverse(a);
  EXPECT_EQ(an.matched_pairing, std::vector<int>({1, 0}));
  EXPECT_EQ(an.given_diagonal.log_product, -std::numeric_limits<double>::infinity());
  EXPECT_EQ(an.given_diagonal.smallest_relative, 0.0);
  EXPECT_EQ(an.matched_diagonal.log_product, 0.0);
  EXPECT_EQ(an.matched_diagonal.smallest_relative, 1.0);
}
