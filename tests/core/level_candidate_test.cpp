// The level D (core/src/level_candidate.hpp, docs/mathematics.md §3
// "Levels"). The levels are checked here against Schur complements and an
// acyclicity test of the test's own, and every D against an eigen-solver
// the code under test does not use (the complex Schur form).
#include "level_candidate.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <memory>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "formation/core/transform.hpp"
#include "support/test_support.hpp"

namespace {

namespace fc = formation::core;
namespace fd = formation::core::detail;
using formation::test::reference_eigenvalues;

// True when m restricted to `at` is triangular up to a symmetric
// permutation: Kahn's algorithm peels off, one at a time, an index with no
// nonzero entry from another remaining index in its row (entries of size
// at most `tol` count as zero).
bool triangular_up_to_permutation(const fc::cmatrix& m, const std::vector<Eigen::Index>& at,
                                  double tol) {
  std::vector<Eigen::Index> left = at;
  while (!left.empty()) {
    const auto free = std::find_if(left.begin(), left.end(), [&](Eigen::Index i) {
      return std::none_of(left.begin(), left.end(),
                          [&](Eigen::Index j) { return j != i && std::abs(m(i, j)) > tol; });
    });
    if (free == left.end()) return false;
    left.erase(free);
  }
  return true;
}

// A = [[U, X], [Y, L + Y U⁻¹ X]] with U upper and L lower triangular and
// X, Y dense: its first k indices form a triangular set, and the Schur
// complement over them is L, triangular too.
fc::cmatrix random_two_level(std::mt19937_64& rng, int n, int k) {
  const fc::cmatrix u =
      fc::cmatrix(formation::test::random_cmatrix(rng, k, k).triangularView<Eigen::Upper>()) +
      2.0 * fc::cmatrix::Identity(k, k);
  const fc::cmatrix l =
      fc::cmatrix(
          formation::test::random_cmatrix(rng, n - k, n - k).triangularView<Eigen::Lower>()) +
      2.0 * fc::cmatrix::Identity(n - k, n - k);
  const fc::cmatrix x = formation::test::random_cmatrix(rng, k, n - k);
  const fc::cmatrix y = formation::test::random_cmatrix(rng, n - k, k);
  fc::cmatrix a(n, n);
  a << u, x, y, l + y * u.triangularView<Eigen::Upper>().solve(x);
  return a;
}

// Every level is a triangular set of the Schur complement of A over the
// levels before it, computed here by elimination, with the pivots on its
// diagonal; the levels partition 0 … n−1.
void expect_levels_of(const fc::cmatrix& a, const std::vector<fd::level>& levels) {
  std::vector<int> seen;
  std::vector<int> eliminated;
  for (const fd::level& lv : levels) {
    std::vector<int> rest;
    for (int i = 0; i < a.rows(); ++i) {
      if (std::find(eliminated.begin(), eliminated.end(), i) == eliminated.end()) {
        rest.push_back(i);
      }
    }
    fc::cmatrix schur = a(rest, rest);
    if (!eliminated.empty()) {
      schur -= a(rest, eliminated) *
               a(eliminated, eliminated).fullPivLu().solve(fc::cmatrix(a(eliminated, rest)));
    }
    std::vector<Eigen::Index> at;
    for (std::size_t p = 0; p < lv.indices.size(); ++p) {
      const auto position = std::find(rest.begin(), rest.end(), lv.indices[p]) - rest.begin();
      ASSERT_LT(position, static_cast<long>(rest.size())) << "index " << lv.indices[p];
      at.push_back(position);
      EXPECT_NEAR(std::abs(lv.pivots(static_cast<Eigen::Index>(p)) - schur(position, position)),
                  0.0, 1e-9 * schur.cwiseAbs().maxCoeff());
    }
    EXPECT_TRUE(triangular_up_to_permutation(schur, at, 1e-9 * schur.cwiseAbs().maxCoeff()));
    seen.insert(seen.end(), lv.indices.begin(), lv.indices.end());
    eliminated.insert(eliminated.end(), lv.indices.begin(), lv.indices.end());
  }
  std::sort(seen.begin(), seen.end());
  std::vector<int> all(static_cast<std::size_t>(a.rows()));
  std::iota(all.begin(), all.end(), 0);
  EXPECT_EQ(seen, all);
}

TEST(LevelCandidate, PropertyLevelsAreTriangularSetsOfTheSchurComplements) {
  std::mt19937_64 rng(20261224);
  std::uniform_real_distribution<double> mass(0.2, 5.0);
  const fc::interrupt never;
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 4 + trial;
    SCOPED_TRACE("n = " + std::to_string(n));
    std::vector<double> masses(static_cast<std::size_t>(n));
    for (double& m : masses) m = mass(rng);
    const fc::cmatrix jacobi = fc::transform::jacobi(n, masses).inverse();
    const std::vector<fd::level> of_jacobi = fd::triangular_levels(jacobi, never);
    ASSERT_EQ(of_jacobi.size(), 2U);
    expect_levels_of(jacobi, of_jacobi);
    const fc::cmatrix built = random_two_level(rng, n, 1 + trial % (n - 1));
    const std::vector<fd::level> of_built = fd::triangular_levels(built, never);
    ASSERT_EQ(of_built.size(), 2U);
    expect_levels_of(built, of_built);
  }
}

// In the paper's chain order Φ⁻¹ is upper Hessenberg: indices that are not
// neighbours form a triangular set, the even ones first (at n = 8 the
// centroid, 7, closes a cycle with 6; at n = 9 it is 8 and joins them).
// What remains is triangular too.
TEST(LevelCandidate, ThePapersChainOrderHasTwoLevelsEvenThenOdd) {
  const fc::transform t = fc::transform::jacobi(8);
  const std::vector<fd::level> levels = fd::triangular_levels(t.inverse(), fc::interrupt{});
  ASSERT_EQ(levels.size(), 2U);
  EXPECT_EQ(levels[0].indices, (std::vector<int>{0, 2, 4, 6}));
  EXPECT_EQ(levels[1].indices, (std::vector<int>{1, 3, 5, 7}));
  expect_levels_of(t.inverse(), levels);
  const fc::transform odd = fc::transform::jacobi(9);
  const std::vector<fd::level> of_odd = fd::triangular_levels(odd.inverse(), fc::interrupt{});
  ASSERT_EQ(of_odd.size(), 2U);
  EXPECT_EQ(of_odd[0].indices, (std::vector<int>{0, 2, 4, 6, 8}));
  EXPECT_EQ(of_odd[1].indices, (std::vector<int>{1, 3, 5, 7}));
}

// A dense matrix has no triangular set of two indices: n levels of one, more
// than max_levels.
TEST(LevelCandidate, ADenseMatrixHasNoLevels) {
  std::mt19937_64 rng(7);
  const fc::cmatrix a = formation::test::random_cmatrix(rng, 10, 10);
  EXPECT_TRUE(fd::triangular_levels(a, fc::interrupt{}).empty());
  EXPECT_FALSE(fd::level_candidate(a, fc::interrupt{}).has_value());
  // no nonzero diagonal entry at all
  const fc::cmatrix swap = (fc::cmatrix(2, 2) << 0.0, 1.0, 1.0, 0.0).finished();
  EXPECT_TRUE(fd::triangular_levels(swap, fc::interrupt{}).empty());
}

// A permuted triangular matrix is one level: d_i = 1/a_ii, and DA is that
// triangular matrix with a unit diagonal, so every eigenvalue is 1.
TEST(LevelCandidate, APermutedTriangularMatrixIsOneLevelWithUnitEigenvalues) {
  std::mt19937_64 rng(11);
  const int n = 5;
  fc::cmatrix lower = fc::cmatrix::Zero(n, n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j <= i; ++j) lower(i, j) = formation::test::random_complex(rng);
    lower(i, i) += fc::complex(2.0, 0.0);
  }
  std::vector<int> p(static_cast<std::size_t>(n));
  std::iota(p.begin(), p.end(), 0);
  std::shuffle(p.begin(), p.end(), rng);
  const fc::cmatrix a = lower(p, p);
  const auto found = fd::level_candidate(a, fc::interrupt{});
  ASSERT_TRUE(found.has_value());
  EXPECT_EQ(found->levels, 1);
  const fc::cmatrix closed_loop = found->d.asDiagonal() * a;
  for (int i = 0; i < n; ++i) EXPECT_NEAR(std::abs(closed_loop(i, i) - 1.0), 0.0, 1e-14);
  // An eigenvalue of multiplicity 5 is found to about ε^(1/5).
  const fc::cvector lambda = reference_eigenvalues(closed_loop);
  for (Eigen::Index i = 0; i < lambda.size(); ++i) {
    EXPECT_NEAR(std::abs(lambda(i) - 1.0), 0.0, 0.02) << lambda(i);
  }
}

// Two levels: the slow one is scaled by c < 1, and DA is stable by an
// independent eigen-solve, for Jacobi chains with and without masses.
TEST(LevelCandidate, TwoLevelsGiveAStableDWithASlowerSecondLevel) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> mass(0.2, 5.0);
  std::vector<double> masses(70);
  for (double& m : masses) m = mass(rng);
  for (const fc::transform& t : {fc::transform::jacobi(70), fc::transform::jacobi(70, masses)}) {
    const fc::cmatrix& a = t.inverse();
    const auto found = fd::level_candidate(a, fc::interrupt{});
    ASSERT_TRUE(found.has_value());
    EXPECT_EQ(found->levels, 2);
    const std::vector<fd::level> levels = fd::triangular_levels(a, fc::interrupt{});
    ASSERT_EQ(levels.size(), 2U);
    // d_i·pivot_i is 1 on the first level and one c < 1 on the second.
    const int first = levels[1].indices.front();
    const fc::complex c = found->d(first) * levels[1].pivots(0);
    EXPECT_NEAR(c.imag(), 0.0, 1e-12);
    EXPECT_GT(c.real(), 0.0);
    EXPECT_LT(c.real(), 1.0);
    for (std::size_t l = 0; l < 2; ++l) {
      for (std::size_t p = 0; p < levels[l].indices.size(); ++p) {
        const fc::complex scaled =
            found->d(levels[l].indices[p]) * levels[l].pivots(static_cast<Eigen::Index>(p));
        EXPECT_NEAR(std::abs(scaled - (l == 0 ? fc::complex(1.0) : c)), 0.0, 1e-12);
      }
    }
    const fc::cvector lambda = reference_eigenvalues(found->d.asDiagonal() * a);
    EXPECT_GT(lambda.real().minCoeff(), 0.0);
    EXPECT_NEAR(lambda.real().minCoeff(), found->min_real_part,
                1e-6 * lambda.cwiseAbs().maxCoeff());
    std::vector<int> sorted = found->ordering;
    std::sort(sorted.begin(), sorted.end());
    for (int i = 0; i < 70; ++i) EXPECT_EQ(sorted[static_cast<std::size_t>(i)], i);
  }
}

// Asked once per level and before every eigen-solve: a stop at any of them
// throws, and the search completes past the last.
TEST(LevelCandidate, EveryQuestionCanStopIt) {
  const fc::transform t = fc::transform::jacobi(70);
  int total = 0;
  const fc::interrupt counting([&] { return ++total < 0; });
  ASSERT_TRUE(fd::level_candidate(t.inverse(), counting).has_value());
  ASSERT_GT(total, 4);
  for (int k = 1; k <= total; ++k) {
    auto asked = std::make_shared<int>(0);
    const fc::interrupt stop([asked, k] { return ++*asked >= k; });
    EXPECT_THROW((void)fd::level_candidate(t.inverse(), stop), fc::interrupted) << "k = " << k;
  }
}

}  // namespace
