// The arrowhead form of a bordered matrix (core/src/arrowhead.hpp) and the
// stabilizer search that evaluates its trial steps with it
// (core/src/greedy_builder.hpp), against eigen-solves of assembled matrices.
#include "arrowhead.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "formation/core/spectrum.hpp"
#include "formation/core/transform.hpp"
#include "greedy_builder.hpp"
#include "support/matrix_near.hpp"
#include "support/spectrum_match.hpp"
#include "support/test_support.hpp"

namespace {

namespace fc = formation::core;
namespace fd = formation::core::detail;
using formation::test::random_complex;
using formation::test::random_cvector;
using formation::test::reference_eigenvalues;

// H = [[diag(λ), u], [δ vᵀ, δ a]], assembled.
fc::cmatrix assemble(const fd::arrowhead& h) {
  const Eigen::Index k = h.lambda.size();
  fc::cmatrix m = fc::cmatrix::Zero(k + 1, k + 1);
  m.topLeftCorner(k, k) = h.lambda.asDiagonal();
  m.topRightCorner(k, 1) = h.u;
  m.bottomLeftCorner(1, k) = h.delta * h.v.transpose();
  m(k, k) = h.delta * h.a;
  return m;
}

// A random arrowhead with eigenvalues λ in the right half plane and a new
// row of size `t`, the shape of a stabilizer's trial step.
fd::arrowhead random_arrowhead(std::mt19937_64& rng, Eigen::Index k, double t) {
  fd::arrowhead h;
  h.lambda = random_cvector(rng, k);
  h.lambda.real() = h.lambda.real().cwiseAbs().array() + 0.1;
  h.u = random_cvector(rng, k);
  h.v = random_cvector(rng, k);
  h.a = random_complex(rng);
  h.delta = t / h.a;
  return h;
}

// The first-order start the search uses: λ_i + δ u_i v_i / λ_i and δ a.
fc::cvector start_of(const fd::arrowhead& h) {
  const Eigen::Index k = h.lambda.size();
  fc::cvector z(k + 1);
  for (Eigen::Index i = 0; i < k; ++i) {
    z(i) = h.lambda(i) + h.delta * h.u(i) * h.v(i) / h.lambda(i);
  }
  z(k) = h.delta * h.a;
  return z;
}

TEST(ArrowheadEigenvalues, MatchAnEigenSolveOfTheAssembledMatrix) {
  std::mt19937_64 rng(20261219);
  for (int trial = 0; trial < 60; ++trial) {
    const Eigen::Index k = 1 + trial % 40;
    const double t = std::pow(10.0, -3.0 + 0.5 * (trial % 8));
    const fd::arrowhead h = random_arrowhead(rng, k, t);
    const fc::cmatrix m = assemble(h);
    const auto roots = fd::arrowhead_eigenvalues(h, start_of(h));
    ASSERT_TRUE(roots.has_value()) << "k = " << k << ", t = " << t;
    EXPECT_SPECTRA_NEAR(*roots, reference_eigenvalues(m), 1e-11 * m.norm())
        << "k = " << k << ", t = " << t;
  }
}

TEST(ArrowheadEigenvalues, KeepThePolesOfAZeroCoupling) {
  // u_i = 0 or v_i = 0 leaves λ_i an eigenvalue (p(μ) has the factor μ − λ_i).
  std::mt19937_64 rng(7);
  fd::arrowhead h = random_arrowhead(rng, 12, 0.3);
  h.u(2) = 0.0;
  h.v(5) = 0.0;
  h.u(9) = 0.0;
  h.v(9) = 0.0;
  const auto roots = fd::arrowhead_eigenvalues(h, start_of(h));
  ASSERT_TRUE(roots.has_value());
  const fc::cmatrix m = assemble(h);
  EXPECT_SPECTRA_NEAR(*roots, reference_eigenvalues(m), 1e-11 * m.norm());
  for (const Eigen::Index i : {2, 5, 9}) {
    EXPECT_LT((roots->array() - h.lambda(i)).abs().minCoeff(), 1e-12) << "pole " << i;
  }
}

TEST(ArrowheadEigenvalues, OfAnEmptyBlockIsTheNewDiagonalEntry) {
  fd::arrowhead h{fc::cvector(0), fc::cvector(0), fc::cvector(0), fc::complex(0.5, 0.0),
                  fc::complex(3.0, -1.0)};
  const auto roots = fd::arrowhead_eigenvalues(h, fc::cvector::Constant(1, 1.0));
  ASSERT_TRUE(roots.has_value());
  EXPECT_NEAR(std::abs((*roots)(0) - fc::complex(1.5, -0.5)), 0.0, 1e-15);
}

TEST(ArrowheadEigenvalues, StartFromEqualValues) {
  // Aberth's iteration needs distinct starts: equal ones are separated.
  std::mt19937_64 rng(11);
  const fd::arrowhead h = random_arrowhead(rng, 8, 0.5);
  const auto roots = fd::arrowhead_eigenvalues(h, fc::cvector::Constant(9, 1.0));
  ASSERT_TRUE(roots.has_value());
  const fc::cmatrix m = assemble(h);
  EXPECT_SPECTRA_NEAR(*roots, reference_eigenvalues(m), 1e-11 * m.norm());
}

TEST(ArrowheadEigenvalues, DeclineANonFiniteStart) {
  std::mt19937_64 rng(3);
  const fd::arrowhead h = random_arrowhead(rng, 4, 0.5);
  fc::cvector start = start_of(h);
  start(1) = fc::complex(std::nan(""), 0.0);
  EXPECT_FALSE(fd::arrowhead_eigenvalues(h, start).has_value());
}

TEST(ArrowheadEigenvectors, AreRightAndLeftEigenvectorsWithLeftTimesRightTheIdentity) {
  std::mt19937_64 rng(99);
  for (const Eigen::Index k : {1, 5, 17, 33}) {
    fd::arrowhead h = random_arrowhead(rng, k, 0.2);
    if (k > 4) h.u(3) = 0.0;  // a root on a pole: the closed form is 0/0 there
    const auto roots = fd::arrowhead_eigenvalues(h, start_of(h));
    ASSERT_TRUE(roots.has_value());
    const fd::arrowhead_basis basis = fd::arrowhead_eigenvectors(h, *roots);
    const fc::cmatrix m = assemble(h);
    const fc::cmatrix identity = fc::cmatrix::Identity(k + 1, k + 1);
    EXPECT_MATRIX_NEAR(m * basis.right, basis.right * roots->asDiagonal(), 1e-10 * m.norm());
    EXPECT_MATRIX_NEAR(basis.left * m, roots->asDiagonal() * basis.left,
                       1e-10 * m.norm() * basis.left.norm());
    EXPECT_MATRIX_NEAR(basis.left * basis.right, identity, 1e-9);
  }
}

// Φ⁻¹ with independent Gaussian entries (complex when asked), fixed seed.
fc::cmatrix gaussian(int n, unsigned seed, bool complex_entries) {
  std::mt19937 engine(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  fc::cmatrix a(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      const double re = g(engine);
      a(i, j) = fc::complex(re, complex_entries ? g(engine) : 0.0);
    }
  }
  return a;
}

// ρ of D A by an eigen-solve of the test's own.
double reference_margin(const fc::cmatrix& a, const fc::cvector& d) {
  return fc::eigenvalue_ratio(reference_eigenvalues(d.asDiagonal() * a));
}

template <class Scalar>
double search_margin(const fc::cmatrix& a, fd::trial_method method) {
  const fc::interrupt never;
  fd::greedy_builder<Scalar> builder(a, 3, never, method);
  std::string reason;
  const int first = fd::first_indices(a, 1).front();
  if (!builder.run(first, reason)) {
    ADD_FAILURE() << "the search failed: " << reason;
    return 0.0;
  }
  return reference_margin(a, builder.diagonal());
}

TEST(GreedyBuilder, ArrowheadTrialsFindAsGoodAStepAsEigenSolvedOnes) {
  // Same search, two ways of evaluating its trial steps: both must end
  // stable, and the arrowhead's ρ within a factor 2 of the eigen-solved one
  // (on these inputs they make the same choices; rounding may change a tie).
  for (const unsigned seed : {1U, 2U, 3U}) {
    for (const bool complex_entries : {false, true}) {
      const fc::cmatrix a = gaussian(32, seed, complex_entries);
      const double solved = complex_entries
                                ? search_margin<fc::complex>(a, fd::trial_method::eigen_solve)
                                : search_margin<double>(a, fd::trial_method::eigen_solve);
      const double modelled = complex_entries
                                  ? search_margin<fc::complex>(a, fd::trial_method::arrowhead)
                                  : search_margin<double>(a, fd::trial_method::arrowhead);
      SCOPED_TRACE("seed " + std::to_string(seed) + (complex_entries ? " complex" : " real"));
      EXPECT_GT(solved, 0.0);
      EXPECT_GT(modelled, 0.0);
      EXPECT_GT(modelled, 0.5 * solved);
    }
  }
}

TEST(GreedyBuilder, TheNaturalJacobiChainIsStabilizedWithArrowheadTrials) {
  // Its eigenbases are ill-conditioned from the first steps on: trial steps
  // fall back to eigen-solves, and the result is stable.
  const fc::cmatrix a = fc::transform::jacobi(40).inverse();
  const double modelled = search_margin<double>(a, fd::trial_method::arrowhead);
  const double solved = search_margin<double>(a, fd::trial_method::eigen_solve);
  EXPECT_GT(modelled, 0.0);
  EXPECT_GT(modelled, 0.5 * solved);
}

}  // namespace
