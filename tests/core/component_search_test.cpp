// The component search (core/src/component_search.hpp, docs/stabilizers.md
// §10). Every D it returns, and the ρ it claims from the spectra of its
// components, are checked against an eigen-solver it does not use: the
// complex Schur form of the whole product, scaled as in §9.
#include "component_search.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "formation/core/stabilizer.hpp"
#include "formation/core/transform.hpp"
#include "support/test_support.hpp"

namespace {

namespace fc = formation::core;
namespace fd = formation::core::detail;
using formation::test::reference_eigenvalues;

double ratio_of(const Eigen::VectorXcd& lambda) {
  return lambda.real().minCoeff() / lambda.cwiseAbs().maxCoeff();
}

// eig(D·A) from S⁻¹·D·A·S, S = |D|^½ (no d vanishes here), block by block:
// the strongly connected components of the graph of A (an edge i → j for
// every a_ij ≠ 0), found by the test's own transitive closure. Ordered by
// them, D·A is block triangular, and a whole-matrix solve would only blur
// the multiple eigenvalues the search makes on purpose (ρ = 1 from equal
// singletons, off by ε^(1/m) in an m-fold cluster).
Eigen::VectorXcd reference_spectrum(const fc::cmatrix& a, const fc::cvector& d) {
  const Eigen::Index n = a.rows();
  Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic> reach = a.array() != fc::complex(0.0);
  for (Eigen::Index k = 0; k < n; ++k) {
    for (Eigen::Index i = 0; i < n; ++i) {
      if (reach(i, k)) reach.row(i) = reach.row(i) || reach.row(k);
    }
  }
  const Eigen::VectorXd root = d.cwiseAbs().cwiseSqrt();
  const fc::cvector signed_root = d.cwiseQuotient(root.cast<fc::complex>());
  const fc::cmatrix scaled = signed_root.asDiagonal() * a * root.asDiagonal();
  std::vector<bool> done(static_cast<std::size_t>(n), false);
  Eigen::VectorXcd lambda(n);
  Eigen::Index filled = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (done[static_cast<std::size_t>(i)]) continue;
    std::vector<Eigen::Index> block{i};
    for (Eigen::Index j = i + 1; j < n; ++j) {
      if (reach(i, j) && reach(j, i)) block.push_back(j);
    }
    for (const Eigen::Index j : block) done[static_cast<std::size_t>(j)] = true;
    const auto m = static_cast<Eigen::Index>(block.size());
    lambda.segment(filled, m) = reference_eigenvalues(scaled(block, block));
    filled += m;
  }
  return lambda;
}

// A random matrix whose off-diagonal entries are nonzero with probability
// `density`, with a diagonal of entries of modulus 0.5 to 1.5 (real, or of
// any phase).
fc::cmatrix random_sparse(std::mt19937_64& rng, int n, double density, bool complex_entries) {
  fc::cmatrix a = fc::cmatrix::Zero(n, n);
  std::uniform_real_distribution<double> coin(0.0, 1.0);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      if (i != j && !(coin(rng) < density)) continue;
      fc::complex entry = formation::test::random_complex(rng);
      if (!complex_entries) entry = entry.real();
      if (i == j) entry = (0.5 + coin(rng)) * (entry == 0.0 ? 1.0 : entry / std::abs(entry));
      a(i, j) = entry;
    }
  }
  return a;
}

// False when the search stopped at its work budget (a random graph of this
// density can be strongly connected early).
template <class Scalar>
bool expect_claims_hold(const fc::cmatrix& a, const std::string& name) {
  SCOPED_TRACE(name);
  const fc::interrupt stop;
  std::string reason;
  const std::optional<fd::component_d> found = fd::component_search<Scalar>(a, stop, reason);
  if (!found && reason.find("budget") != std::string::npos) return false;
  EXPECT_TRUE(found.has_value()) << reason;
  if (!found) return false;
  EXPECT_EQ(found->ordering.size(), static_cast<std::size_t>(a.rows()));
  if (found->d.size() != a.rows()) {
    ADD_FAILURE() << "d has " << found->d.size() << " entries";
    return false;
  }
  const Eigen::VectorXcd lambda = reference_spectrum(a, found->d);
  EXPECT_GT(lambda.real().minCoeff(), 0.0);
  EXPECT_NEAR(found->ratio, ratio_of(lambda), 1e-6 * ratio_of(lambda));
  EXPECT_EQ(fc::is_real(found->d), fc::is_real(a));  // a real A gets a real D
  return true;
}

// A component merged wrongly (a reach missed, an edge the wrong way) would
// put eigenvalues where the search does not look, and the ρ it claims would
// not be that of D·A.
TEST(ComponentSearch, PropertyItsRatioIsThatOfTheWholeProduct) {
  std::mt19937_64 rng(20261225);
  int found = 0;
  for (const int n : {6, 12, 24}) {
    for (const double degree : {1.0, 2.0, 3.0}) {  // nonzero entries a row, on average
      for (int draw = 0; draw < 4; ++draw) {
        const std::string name = "n = " + std::to_string(n) + ", degree " + std::to_string(degree) +
                                 ", draw " + std::to_string(draw);
        const double density = degree / n;
        found += expect_claims_hold<double>(random_sparse(rng, n, density, false), name + ", real");
        found += expect_claims_hold<fc::complex>(random_sparse(rng, n, density, true),
                                                 name + ", complex");
      }
    }
  }
  std::printf("  %d of 72 found within the budget\n", found);
  EXPECT_GE(found, 36) << "of 72: too few to test the property";
}

TEST(ComponentSearch, JacobiChainsInThePapersOrderAreStabilizedInRealArithmetic) {
  for (const int n : {3, 10, 40}) {
    EXPECT_TRUE(
        expect_claims_hold<double>(fc::transform::jacobi(n).inverse(), "n = " + std::to_string(n)));
  }
}

// A Jacobi chain's Φ⁻¹ is upper Hessenberg up to rounding (its entries
// below the subdiagonal are ~1e-17, computed by an LU): those count as zero.
TEST(ComponentSearch, StructuralZerosAreEntriesAtTheLevelOfRounding) {
  EXPECT_TRUE(fd::has_structural_zeros(fc::transform::jacobi(10).inverse()));
  std::mt19937_64 rng(7);
  fc::cmatrix dense = formation::test::random_cmatrix(rng, 10, 10);
  EXPECT_FALSE(fd::has_structural_zeros(dense));
  dense(3, 3) = 0.0;  // the diagonal does not count
  EXPECT_FALSE(fd::has_structural_zeros(dense));
  dense(3, 4) = 1e-18;
  EXPECT_TRUE(fd::has_structural_zeros(dense));
}

// One zero in a dense 40×40: every principal block is irreducible, each
// trial an eigen-solve of the whole block, and the search stops at its
// budget; the greedy search, which ran beside it, gives the D.
TEST(ComponentSearch, ANearlyDenseMatrixPassesTheBudgetAndTheGreedySearchAnswers) {
  std::mt19937_64 rng(11);
  fc::cmatrix a = formation::test::random_cmatrix(rng, 40, 40).real().cast<fc::complex>();
  a(0, 1) = 0.0;
  ASSERT_TRUE(fd::has_structural_zeros(a));
  const fc::interrupt stop;
  std::string reason;
  EXPECT_FALSE(fd::component_search<double>(a, stop, reason).has_value());
  EXPECT_NE(reason.find("budget"), std::string::npos) << reason;

  fc::stabilizer_options options;
  std::vector<fc::search_kind> announced;
  options.before_search = [&](int, bool, fc::search_kind kind) { announced.push_back(kind); };
  const auto result = fc::stabilize_single(a, options);
  ASSERT_TRUE(std::holds_alternative<fc::single_stabilizer>(result));
  EXPECT_TRUE(std::get<fc::single_stabilizer>(result).verified.stable);
  EXPECT_EQ(announced, (std::vector{fc::search_kind::greedy, fc::search_kind::components}));

  announced.clear();
  a(0, 1) = 0.5;  // dense: the component search is not tried
  (void)fc::stabilize_single(a, options);
  EXPECT_EQ(announced, std::vector{fc::search_kind::greedy});
}

// The bar for the paper's chain order at n = 100, given pairing:
// ρ no worse than the 0.0517 of the greedy search before, read here by a
// long-double eigen-solver of the scaled product.
TEST(ComponentSearch, TheChainAtOneHundredAgentsKeepsTheRatioOfTheGreedySearch) {
  const fc::transform t = fc::transform::jacobi(100);
  const auto result = fc::stabilize_single(t);
  ASSERT_TRUE(std::holds_alternative<fc::single_stabilizer>(result));
  const fc::cvector& d = std::get<fc::single_stabilizer>(result).d;
  using long_matrix = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
  const Eigen::VectorXd root = d.cwiseAbs().cwiseSqrt();
  const long_matrix scaled =
      (d.real().cwiseQuotient(root).asDiagonal() * t.inverse().real() * root.asDiagonal())
          .cast<long double>();
  const Eigen::EigenSolver<long_matrix> solver(scaled, false);
  ASSERT_EQ(solver.info(), Eigen::Success);
  const auto lambda = solver.eigenvalues();
  const long double ratio = lambda.real().minCoeff() / lambda.cwiseAbs().maxCoeff();
  EXPECT_GT(static_cast<double>(ratio), 0.0517);
}

}  // namespace
