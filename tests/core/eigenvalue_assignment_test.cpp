// Tests of the multiplicative inverse eigenvalue solver. Every verdict is
// re-derived here from the returned d: eig(DA) by Eigen's complex Schur form
// (test_support.hpp) and the multiset comparison by an exhaustive
// branch-and-bound over bijections written below, neither of which the code
// under test uses.
#include "formation/core/eigenvalue_assignment.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <functional>
#include <iostream>
#include <limits>
#include <random>
#include <vector>

#include "formation/core/interrupt.hpp"
#include "formation/core/transform.hpp"
#include "support/test_support.hpp"

namespace {

using namespace formation::core;
using formation::test::catch_precondition;
using formation::test::contains_any;
using formation::test::reference_eigenvalues;

// min over bijections π of max_k |a_k − b_π(k)|, by depth-first search over
// partial bijections, pruned when a partial maximum reaches the best found.
// Exhaustive, so exact; meant for n ≤ 10 with separated values.
double brute_matching_distance(const cvector& a, const cvector& b) {
  const auto n = static_cast<int>(a.size());
  double best = std::numeric_limits<double>::infinity();
  std::vector<char> used(static_cast<std::size_t>(n), 0);
  std::function<void(int, double)> place = [&](int i, double worst) {
    if (worst >= best) return;
    if (i == n) {
      best = worst;
      return;
    }
    for (int j = 0; j < n; ++j) {
      if (used[static_cast<std::size_t>(j)]) continue;
      used[static_cast<std::size_t>(j)] = 1;
      place(i + 1, std::max(worst, std::abs(a(i) - b(j))));
      used[static_cast<std::size_t>(j)] = 0;
    }
  };
  place(0, 0.0);
  return best;
}

// True when every element of `a` is within tol of exactly one element of
// `b` and that pairing is a bijection. Valid as a multiset test when the
// elements of b are more than 2·tol apart (checked): then no other pairing
// within tol exists. Used at n = 40, beyond the exhaustive search.
::testing::AssertionResult separated_match_within(const cvector& a, const cvector& b, double tol) {
  for (Eigen::Index i = 0; i < b.size(); ++i)
    for (Eigen::Index j = i + 1; j < b.size(); ++j)
      if (std::abs(b(i) - b(j)) <= 2.0 * tol)
        return ::testing::AssertionFailure() << "targets " << i << ", " << j << " too close";
  std::vector<int> hits(static_cast<std::size_t>(b.size()), 0);
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    int partners = 0;
    for (Eigen::Index j = 0; j < b.size(); ++j) {
      if (std::abs(a(i) - b(j)) <= tol) {
        ++partners;
        ++hits[static_cast<std::size_t>(j)];
      }
    }
    if (partners != 1)
      return ::testing::AssertionFailure()
             << a(i) << " has " << partners << " targets within " << tol;
  }
  for (const int h : hits)
    if (h != 1) return ::testing::AssertionFailure() << "not a bijection";
  return ::testing::AssertionSuccess();
}

// Distance of eig(diag(d) A), computed here, to the targets.
double independent_residual(const cmatrix& a, const cvector& d, const cvector& targets) {
  return brute_matching_distance(reference_eigenvalues(d.asDiagonal() * a), targets);
}

cmatrix random_real_matrix(std::mt19937_64& rng, int n) {
  cmatrix m(n, n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) m(i, j) = formation::test::uniform(rng, -1.0, 1.0);
  return m;
}

// |d_k| in [½, 3/2], random phase (complex) or random sign (real).
cvector random_diagonal(std::mt19937_64& rng, int n, bool real) {
  cvector d(n);
  for (int k = 0; k < n; ++k) {
    const double size = formation::test::uniform(rng, 0.5, 1.5);
    d(k) = real ? complex(formation::test::uniform(rng, -1.0, 1.0) < 0 ? -size : size, 0.0)
                : std::polar(size, formation::test::uniform(rng, 0.0, 2.0 * std::acos(-1.0)));
  }
  return d;
}

TEST(EigenvalueAssignmentMatching, BruteForceAgreesWithTheLibraryOnRandomMultisets) {
  std::mt19937_64 rng(11);
  for (int n = 1; n <= 7; ++n) {
    for (int trial = 0; trial < 20; ++trial) {
      const cvector a = formation::test::random_cvector(rng, n);
      const cvector b = formation::test::random_cvector(rng, n);
      EXPECT_DOUBLE_EQ(matching_distance(a, b), brute_matching_distance(a, b)) << n;
    }
  }
  // Greedy nearest-first takes the closest pair (1, 0.6) first and is left
  // with (0, 1.7): 1.7. The only other bijection, (0, 0.6) and (1, 1.7),
  // has maximum 0.7, which is the distance.
  EXPECT_DOUBLE_EQ(matching_distance(cvector{{0.0, 1.0}}, cvector{{0.6, 1.7}}), 0.7);
  EXPECT_DOUBLE_EQ(brute_matching_distance(cvector{{0.0, 1.0}}, cvector{{0.6, 1.7}}), 0.7);
}

struct random_case {
  int n;
  bool real;
  std::uint64_t seed;
  int starts = assignment_options{}.max_starts;
};

void check_random_case(const random_case& c) {
  std::mt19937_64 rng(c.seed);
  const cmatrix a =
      c.real ? random_real_matrix(rng, c.n) : formation::test::random_cmatrix(rng, c.n, c.n);
  const cvector d_star = random_diagonal(rng, c.n, c.real);
  const cvector mu = reference_eigenvalues(d_star.asDiagonal() * a);
  assignment_options options;
  options.max_starts = c.starts;
  const auto result = assign_eigenvalues(a, mu, options);
  ASSERT_TRUE(std::holds_alternative<assignment>(result))
      << "n=" << c.n << " real=" << c.real << " seed=" << c.seed << ": "
      << std::get<no_assignment>(result).reason;
  const auto& got = std::get<assignment>(result);
  const double scale = mu.cwiseAbs().maxCoeff();
  const double residual = independent_residual(a, got.d, mu);
  EXPECT_LE(residual, 1e-8 * scale) << "n=" << c.n << " seed=" << c.seed;
  EXPECT_NEAR(got.residual, residual, 1e-8 * scale);
  EXPECT_GE(got.condition, 1.0);
  EXPECT_GE(got.starts_tried, 1);
  if (c.real) {
    EXPECT_TRUE(got.real) << "n=" << c.n << " seed=" << c.seed;
    EXPECT_TRUE((got.d.imag().array() == 0.0).all());
  }
}

TEST(EigenvalueAssignment, RecoversTheSpectrumOfARandomComplexDiagonalScaling) {
  for (int n = 2; n <= 10; ++n)
    for (std::uint64_t seed = 1; seed <= 3; ++seed)
      check_random_case({n, false, 100 * seed + static_cast<std::uint64_t>(n)});
}

// Real solutions are a few among the n! complex ones: the default 16
// starts miss the real d of 2 of these 27 cases (n = 5 and 8), 64 find all.
TEST(EigenvalueAssignment, RealMatrixAndRealScalingGiveARealD) {
  for (int n = 2; n <= 10; ++n)
    for (std::uint64_t seed = 1; seed <= 3; ++seed)
      check_random_case({n, true, 200 * seed + static_cast<std::uint64_t>(n), 64});
}

// A real A with a spectrum that is not conjugate-closed: only a complex d
// can reach it.
TEST(EigenvalueAssignment, RealMatrixWithANonConjugateClosedSpectrumGetsAComplexD) {
  std::mt19937_64 rng(5);
  const cmatrix a = random_real_matrix(rng, 5);
  const cvector d_star = random_diagonal(rng, 5, false);
  const cvector mu = reference_eigenvalues(d_star.asDiagonal() * a);
  const auto result = assign_eigenvalues(a, mu);
  ASSERT_TRUE(std::holds_alternative<assignment>(result)) << std::get<no_assignment>(result).reason;
  const auto& got = std::get<assignment>(result);
  EXPECT_FALSE(got.real);
  EXPECT_LE(independent_residual(a, got.d, mu), 1e-8 * mu.cwiseAbs().maxCoeff());
}

// 2×2: trace(DA) = d1 a11 + d2 a22 = μ1 + μ2 and det(DA) = d1 d2 det A =
// μ1 μ2. Eliminating d2 = (s − d1 a11)/a22 gives
//   a11 det A · d1² − s det A · d1 + p a22 = 0,
// whose two roots give the two solutions; the solver's d is one of them.
TEST(EigenvalueAssignment, TwoByTwoMatchesTheClosedForm) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 10; ++trial) {
    const cmatrix a = formation::test::random_cmatrix(rng, 2, 2);
    const cvector mu = formation::test::random_cvector(rng, 2);
    const complex s = mu(0) + mu(1), p = mu(0) * mu(1);
    const complex det = a(0, 0) * a(1, 1) - a(0, 1) * a(1, 0);
    const complex qa = a(0, 0) * det, qb = -s * det, qc = p * a(1, 1);
    const complex root = std::sqrt(qb * qb - 4.0 * qa * qc);
    std::vector<cvector> closed;
    for (const complex d1 : {(-qb + root) / (2.0 * qa), (-qb - root) / (2.0 * qa)}) {
      closed.push_back(cvector{{d1, (s - d1 * a(0, 0)) / a(1, 1)}});
    }
    const auto result = assign_eigenvalues(a, mu);
    ASSERT_TRUE(std::holds_alternative<assignment>(result))
        << std::get<no_assignment>(result).reason;
    const cvector& d = std::get<assignment>(result).d;
    const double gap =
        std::min((d - closed[0]).cwiseAbs().maxCoeff(), (d - closed[1]).cwiseAbs().maxCoeff());
    EXPECT_LE(gap, 1e-8 * closed[0].cwiseAbs().maxCoeff()) << trial;
  }
}

// A = I: DA = diag(d), so the spectrum is the d_k themselves. Targets ±i
// are conjugate-closed, yet no real d reaches them (a real diagonal has a
// real spectrum); the complex d is {i, −i} in some order.
TEST(EigenvalueAssignment, ConjugateClosedTargetsWithoutARealSolution) {
  const cmatrix a = cmatrix::Identity(2, 2);
  const cvector mu{{complex(0, 1), complex(0, -1)}};
  const auto refused = assign_eigenvalues(a, mu);
  ASSERT_TRUE(std::holds_alternative<no_assignment>(refused));
  EXPECT_EQ(std::get<no_assignment>(refused).kind, assignment_failure::no_real_solution_found);
  EXPECT_TRUE(contains_any(std::get<no_assignment>(refused).reason, {"real"}));

  assignment_options allow;
  allow.allow_complex_for_real = true;
  const auto result = assign_eigenvalues(a, mu, allow);
  ASSERT_TRUE(std::holds_alternative<assignment>(result)) << std::get<no_assignment>(result).reason;
  const auto& got = std::get<assignment>(result);
  EXPECT_FALSE(got.real);
  EXPECT_LE(brute_matching_distance(got.d, mu), 1e-12);
}

TEST(EigenvalueAssignment, JacobiTransformWithDistinctTargets) {
  const cmatrix a = transform::jacobi(6).inverse();
  cvector mu(6);
  for (int k = 0; k < 6; ++k) mu(k) = k + 1.0;
  assignment_options options;
  options.allow_complex_for_real = true;
  const auto result = assign_eigenvalues(a, mu, options);
  ASSERT_TRUE(std::holds_alternative<assignment>(result)) << std::get<no_assignment>(result).reason;
  const auto& got = std::get<assignment>(result);
  EXPECT_LE(independent_residual(a, got.d, mu), 1e-8 * 6.0);
  EXPECT_TRUE(got.real);
  std::cout << "jacobi(6), targets 1..6: real=" << got.real << " d=" << got.d.transpose()
            << " condition=" << got.condition << " starts=" << got.starts_tried << "\n";
}

// Six targets at 1: at a solution DA = I + N with N nilpotent (A is not
// diagonal, so N ≠ 0), the eigenvalue map is not differentiable there and
// the eigenvalue Jacobian is singular. The characteristic-polynomial model
// converges instead; the computed eigenvalues of DA then scatter around 1
// by about (ε‖DA‖)^(1/6), so the accepted residual is the multiplicity-6
// bound tolerance^(1/6), and the test checks the polynomial directly:
// det(zI − DA) = (z − 1)⁶ at points off the cluster, by LU here.
TEST(EigenvalueAssignment, JacobiTransformWithARepeatedTarget) {
  const cmatrix a = transform::jacobi(6).inverse();
  const cvector mu = cvector::Ones(6);
  const auto result = assign_eigenvalues(a, mu);
  ASSERT_TRUE(std::holds_alternative<assignment>(result)) << std::get<no_assignment>(result).reason;
  const auto& got = std::get<assignment>(result);
  EXPECT_EQ(got.multiplicity, 6);
  ASSERT_TRUE(got.polynomial_residual.has_value());
  const cmatrix da = got.d.asDiagonal() * a;
  for (const complex z : {complex(2.0, 0.0), complex(1.0, 1.5), complex(-0.5, -1.0)}) {
    const complex p = formation::test::reference_determinant(z * cmatrix::Identity(6, 6) - da);
    const complex q = std::pow(z - 1.0, 6);
    EXPECT_LE(std::abs(p - q), 1e-7 * std::abs(q)) << z;
  }
  // Every computed eigenvalue is within the multiplicity-6 bound of 1.
  EXPECT_LE(independent_residual(a, got.d, mu), std::pow(1e-9, 1.0 / 6.0));
  std::cout << "repeated targets: real=" << got.real << " residual=" << got.residual
            << " polynomial residual=" << *got.polynomial_residual << " condition=" << got.condition
            << "\n";
}

// A = [[0, 1], [1, 1]]: the 1×1 principal minor a11 vanishes. For
// D = diag(d1, d2), trace(DA) = d2 and det(DA) = d1 d2 det A = −d1 d2.
// Targets {1, −1} need trace 0, so d2 = 0, and then det(DA) = 0 ≠ −1 =
// μ1 μ2: no D, real or complex, exists. (They are a limit of reachable
// spectra, d2 = 1/d1 → 0, which the growth guard stops.)
TEST(EigenvalueAssignment, AVanishingPrincipalMinorMakesTheTargetsUnreachable) {
  const cmatrix a{{0.0, 1.0}, {1.0, 1.0}};
  const cvector mu{{1.0, -1.0}};
  assignment_options options;
  options.allow_complex_for_real = true;
  const auto result = assign_eigenvalues(a, mu, options);
  ASSERT_TRUE(std::holds_alternative<no_assignment>(result))
      << "d = " << std::get<assignment>(result).d.transpose();
  const auto& no = std::get<no_assignment>(result);
  EXPECT_EQ(no.kind, assignment_failure::not_found);
  EXPECT_TRUE(contains_any(no.reason, {"{0}"})) << no.reason;
  EXPECT_GT(no.best_residual, 0.0);
  std::cout << no.reason << "\n";

  const auto real_only = assign_eigenvalues(a, mu);
  ASSERT_TRUE(std::holds_alternative<no_assignment>(real_only));
  EXPECT_EQ(std::get<no_assignment>(real_only).kind, assignment_failure::no_real_solution_found);
}

// Every 1×1 minor of [[0, 1], [1, 0]] vanishes: trace(DA) = 0 for all D,
// and targets summing to 3 are impossible. A singular A (det = 0) puts 0
// in every spectrum, so targets without 0 are impossible.
TEST(EigenvalueAssignment, ProvedImpossibleWhenEveryMinorOfASizeVanishes) {
  const auto swap = assign_eigenvalues(cmatrix{{0.0, 1.0}, {1.0, 0.0}}, cvector{{1.0, 2.0}});
  ASSERT_TRUE(std::holds_alternative<no_assignment>(swap));
  EXPECT_EQ(std::get<no_assignment>(swap).kind, assignment_failure::proved_impossible);
  EXPECT_TRUE(contains_any(std::get<no_assignment>(swap).reason, {"size 1"}));

  const cmatrix singular{{1.0, 2.0, 0.0}, {2.0, 4.0, 0.0}, {0.0, 0.0, 1.0}};
  const auto sing = assign_eigenvalues(singular, cvector{{1.0, 2.0, 3.0}});
  ASSERT_TRUE(std::holds_alternative<no_assignment>(sing));
  EXPECT_EQ(std::get<no_assignment>(sing).kind, assignment_failure::proved_impossible);
  EXPECT_TRUE(contains_any(std::get<no_assignment>(sing).reason, {"size 3"}));
}

TEST(EigenvalueAssignment, PreconditionsThrow) {
  const cmatrix a = cmatrix::Identity(3, 3);
  const cvector mu{{1.0, 2.0, 3.0}};
  EXPECT_EQ(catch_precondition([&] { (void)assign_eigenvalues(cmatrix::Ones(2, 3), mu); }).field,
            "inverse");
  cmatrix nan_a = a;
  nan_a(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(catch_precondition([&] { (void)assign_eigenvalues(nan_a, mu); }).field, "inverse/1/2");
  EXPECT_EQ(catch_precondition([&] {
              (void)assign_eigenvalues(a, cvector{{1.0, 2.0}});
            }).field,
            "targets");
  cvector inf_mu = mu;
  inf_mu(2) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(catch_precondition([&] { (void)assign_eigenvalues(a, inf_mu); }).field, "targets/2");
  assignment_options bad;
  bad.tolerance = 0.0;
  EXPECT_EQ(catch_precondition([&] { (void)assign_eigenvalues(a, mu, bad); }).field, "tolerance");
  EXPECT_TRUE(catch_precondition([&] { (void)matching_distance(mu, cvector{{1.0}}); }).thrown);
}

TEST(EigenvalueAssignment, StopsWhenInterrupted) {
  std::mt19937_64 rng(3);
  const cmatrix a = formation::test::random_cmatrix(rng, 6, 6);
  const cvector mu = formation::test::random_cvector(rng, 6);
  assignment_options options;
  int asked = 0;
  options.stop = interrupt([&] { return ++asked > 3; });
  EXPECT_THROW((void)assign_eigenvalues(a, mu, options), interrupted);
  EXPECT_GT(asked, 3);
}

// n = 40, complex A: the spectrum of a random complex scaling is reached.
// (Real A at n = 40 is not tested: neither a real nor a complex d is found
// from the default starts there, see eigenvalue_assignment.hpp.)
TEST(EigenvalueAssignment, FortyAgents) {
  std::mt19937_64 rng(40);
  const int n = 40;
  const cmatrix a = formation::test::random_cmatrix(rng, n, n);
  const cvector d_star = random_diagonal(rng, n, false);
  const cvector mu = reference_eigenvalues(d_star.asDiagonal() * a);
  assignment_options options;
  options.enough_solutions = 1;
  const auto result = assign_eigenvalues(a, mu, options);
  ASSERT_TRUE(std::holds_alternative<assignment>(result)) << std::get<no_assignment>(result).reason;
  const auto& got = std::get<assignment>(result);
  const cvector ev = reference_eigenvalues(got.d.asDiagonal() * a);
  EXPECT_TRUE(separated_match_within(ev, mu, 1e-8 * mu.cwiseAbs().maxCoeff()));
}

}  // namespace
