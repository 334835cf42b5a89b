// Pairings of coordinates and agents (pairing.hpp) and the stabilizer,
// verification and simulation with them. The ground truths are computed
// here by other means: maximum products by brute force over every
// permutation, P as an explicit 0/1 matrix, eigenvalues by the complex
// Schur form (test_support.hpp), transients by a dense sweep of the matrix
// exponential (Eigen's unsupported MatrixFunctions).
#include "formation/core/pairing.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <set>
#include <unsupported/Eigen/MatrixFunctions>
#include <vector>

#include "formation/core/double_integrator.hpp"
#include "formation/core/simulation.hpp"
#include "formation/core/stabilizer.hpp"
#include "formation/core/verification.hpp"
#include "support/matrix_near.hpp"
#include "support/spectrum_match.hpp"
#include "support/test_support.hpp"

namespace {

using namespace formation::core;
using formation::test::reference_eigenvalues;

// P with P_{k,σ(k)} = 1, so (P e)_k = e_{σ(k)}.
Eigen::MatrixXd pairing_matrix(const std::vector<int>& sigma) {
  const auto n = static_cast<Eigen::Index>(sigma.size());
  Eigen::MatrixXd p = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index k = 0; k < n; ++k) p(k, sigma[static_cast<std::size_t>(k)]) = 1.0;
  return p;
}

cmatrix k_z_of(const cmatrix& a, const cvector& d, const std::vector<int>& sigma) {
  return a * d.asDiagonal() * pairing_matrix(sigma).cast<complex>();
}

double product(const cmatrix& a, const std::vector<int>& sigma) {
  double p = 1.0;
  for (std::size_t k = 0; k < sigma.size(); ++k) {
    p *= std::abs(a(sigma[k], static_cast<Eigen::Index>(k)));
  }
  return p;
}

struct brute_force {
  double best = 0.0;
  std::set<std::vector<int>> optima;  // within a relative `tie` of best
};

brute_force maximise(const cmatrix& a, double tie) {
  std::vector<int> sigma(static_cast<std::size_t>(a.rows()));
  std::iota(sigma.begin(), sigma.end(), 0);
  brute_force out;
  std::vector<std::pair<double, std::vector<int>>> all;
  do {
    const double p = product(a, sigma);
    out.best = std::max(out.best, p);
    all.emplace_back(p, sigma);
  } while (std::next_permutation(sigma.begin(), sigma.end()));
  for (const auto& [p, s] : all) {
    if (out.best > 0.0 && p >= out.best * (1.0 - tie)) out.optima.insert(s);
  }
  return out;
}

// max over t of ‖e^{−K t}‖₂ on a grid over [0, 20 / min Re λ], finer near 0
// where the peak lies.
double transient_peak(const cmatrix& k) {
  const double rate = reference_eigenvalues(k).real().minCoeff();
  double peak = 1.0;
  for (int i = 1; i <= 300; ++i) {
    const double t = 20.0 / rate * std::pow(i / 300.0, 2.0);
    const cmatrix e = (-(k * t)).exp();
    peak = std::max(peak, Eigen::JacobiSVD<cmatrix>(e).singularValues()(0));
  }
  return peak;
}

single_stabilizer expect_found(stabilization<single_stabilizer> result) {
  if (const auto* failure = std::get_if<no_stabilizer>(&result)) {
    ADD_FAILURE() << "no stabilizer (" << to_string(failure->kind) << "): " << failure->reason;
    return {};
  }
  return std::get<single_stabilizer>(std::move(result));
}

stabilizer_options with_pairing(pairing_choice choice, std::vector<int> sigma = {}) {
  stabilizer_options options;
  options.pairing = choice;
  options.explicit_pairing = std::move(sigma);
  return options;
}

TEST(Pairing, PermutationHelpersAgreeWithTheExplicitMatrix) {
  std::mt19937_64 rng(101);
  for (int n = 2; n <= 9; ++n) {
    std::vector<int> sigma = identity_pairing(n);
    std::shuffle(sigma.begin(), sigma.end(), rng);
    ASSERT_TRUE(is_permutation(sigma, n));
    const cmatrix a = formation::test::random_cmatrix(rng, n, n);
    const cvector d = formation::test::random_cvector(rng, n);
    const cvector e = formation::test::random_cvector(rng, n);
    const cmatrix p = pairing_matrix(sigma).cast<complex>();
    EXPECT_MATRIX_NEAR(permuted_rows(a, sigma), cmatrix(p * a), 0.0);
    EXPECT_MATRIX_NEAR(apply_pairing(sigma, e), cvector(p * e), 0.0);
    EXPECT_MATRIX_NEAR(apply_pairing_transpose(sigma, e), cvector(p.transpose() * e), 0.0);
    EXPECT_MATRIX_NEAR(paired_gain(a, d, sigma), k_z_of(a, d, sigma), 1e-15);
    EXPECT_NEAR(log_pairing_product(a, sigma), std::log(product(a, sigma)), 1e-12);
  }
  EXPECT_TRUE(is_identity(identity_pairing(5)));
  EXPECT_FALSE(is_identity({1, 0}));
  EXPECT_FALSE(is_permutation({0, 0, 2}, 3));
  EXPECT_FALSE(is_permutation({0, 1}, 3));
  EXPECT_FALSE(is_permutation({0, 3, 1}, 3));
  EXPECT_FALSE(is_permutation({-1, 0, 1}, 3));
}

TEST(Pairing, PropertyMatchedProductIsTheBruteForceMaximum) {
  std::mt19937_64 rng(103);
  std::bernoulli_distribution zero(0.25);
  for (int trial = 0; trial < 60; ++trial) {
    const int n = 2 + trial % 6;  // 2..7
    cmatrix a = formation::test::random_cmatrix(rng, n, n);
    if (trial % 2 == 0) a = cmatrix(a.real().cast<complex>());
    if (trial % 3 == 0) {
      for (Eigen::Index i = 0; i < n; ++i)
        for (Eigen::Index j = 0; j < n; ++j)
          if (zero(rng)) a(i, j) = 0.0;
    }
    const brute_force truth = maximise(a, 1e-12);
    const pairing_matches m = matched_pairing(a);
    SCOPED_TRACE("trial " + std::to_string(trial));
    if (truth.best == 0.0) {
      EXPECT_FALSE(m.found());
      EXPECT_FALSE(m.reason.empty());
      continue;
    }
    ASSERT_TRUE(m.found()) << m.reason;
    ASSERT_EQ(m.optima.size(), 1u);
    ASSERT_TRUE(is_permutation(m.optima.front(), n));
    EXPECT_NEAR(product(a, m.optima.front()), truth.best, 1e-12 * truth.best);
    EXPECT_NEAR(m.log_product, std::log(truth.best), 1e-12);
  }
}

// Entries from {1, 2, 3} (and zeros) make many exact ties: the enumerated
// optima must be exactly the brute-force maximisers when there are at most 8.
TEST(Pairing, PropertyTiedOptimaAreEnumeratedExactly) {
  std::mt19937_64 rng(107);
  std::uniform_int_distribution<int> entry(0, 3);
  int with_ties = 0;
  for (int trial = 0; trial < 80; ++trial) {
    const int n = 3 + trial % 4;  // 3..6
    cmatrix a(n, n);
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = 0; j < n; ++j) a(i, j) = static_cast<double>(entry(rng));
    const brute_force truth = maximise(a, 1e-12);
    const pairing_matches m = matched_pairing(a, matched_pairing_ties);
    SCOPED_TRACE("trial " + std::to_string(trial));
    if (truth.best == 0.0) {
      EXPECT_FALSE(m.found());
      continue;
    }
    ASSERT_TRUE(m.found());
    const std::set<std::vector<int>> found(m.optima.begin(), m.optima.end());
    EXPECT_EQ(found.size(), m.optima.size()) << "an optimum listed twice";
    for (const auto& s : m.optima) EXPECT_TRUE(truth.optima.count(s)) << "not optimal";
    if (truth.optima.size() <= static_cast<std::size_t>(matched_pairing_ties)) {
      EXPECT_EQ(found, truth.optima);
      EXPECT_FALSE(m.more_ties);
    } else {
      EXPECT_EQ(m.optima.size(), static_cast<std::size_t>(matched_pairing_ties));
      EXPECT_TRUE(m.more_ties);
    }
    if (truth.optima.size() > 1) ++with_ties;
  }
  EXPECT_GT(with_ties, 20);  // the property was exercised on ties
}

TEST(Pairing, KnownTiesAreCountedAndCapped) {
  // 2×2 blocks of ones on the diagonal, 0.1 elsewhere: 2·2·2 = 8 optima.
  cmatrix a = cmatrix::Constant(6, 6, 0.1);
  for (int b = 0; b < 3; ++b) a.block(2 * b, 2 * b, 2, 2).setOnes();
  const pairing_matches all = matched_pairing(a, 8);
  EXPECT_EQ(all.optima.size(), 8u);
  EXPECT_FALSE(all.more_ties);
  const pairing_matches capped = matched_pairing(a, 3);
  EXPECT_EQ(capped.optima.size(), 3u);
  EXPECT_TRUE(capped.more_ties);
  EXPECT_EQ(capped.optima.front(), all.optima.front());
  // Jacobi n = 6: the brute-force maximisers, ties within rounding.
  const cmatrix j6 = transform::jacobi(6).inverse();
  const brute_force truth = maximise(j6, 1e-9);
  const pairing_matches m = matched_pairing(j6, 8);
  EXPECT_EQ(std::set<std::vector<int>>(m.optima.begin(), m.optima.end()), truth.optima);
  EXPECT_EQ(truth.optima.size(), 2u);
}

TEST(Pairing, ZeroEntriesAreForbiddenAndStructuralSingularityIsAValue) {
  // Only the anti-diagonal is nonzero, with a small entry: it must be used.
  cmatrix a = cmatrix::Zero(4, 4);
  for (int k = 0; k < 4; ++k) a(3 - k, k) = k == 2 ? 1e-6 : 5.0;
  a(0, 0) = 100.0;  // tempting, but row 0 is then left without a partner for column 3
  const pairing_matches m = matched_pairing(a, 8);
  ASSERT_TRUE(m.found());
  EXPECT_EQ(m.optima, (std::vector<std::vector<int>>{{3, 2, 1, 0}}));

  // Columns 0, 1, 2 nonzero only in rows 0 and 1: no perfect matching.
  cmatrix s = cmatrix::Ones(4, 4);
  s.block(2, 0, 2, 3).setZero();
  ASSERT_EQ(maximise(s, 0.0).best, 0.0);
  const pairing_matches none = matched_pairing(s, 8);
  EXPECT_FALSE(none.found());
  EXPECT_TRUE(formation::test::contains_any(none.reason, {"structurally singular"}));
  EXPECT_TRUE(formation::test::contains_any(none.reason, {"{0, 1, 2}"})) << none.reason;
  // the stabilizer says it is impossible, as a value
  const auto result = stabilize_single(s, with_pairing(pairing_choice::matched));
  ASSERT_TRUE(std::holds_alternative<no_stabilizer>(result));
  EXPECT_EQ(std::get<no_stabilizer>(result).kind, failure_kind::proved_impossible);
}

TEST(Pairing, BadInputsArePreconditionErrors) {
  const cmatrix a = transform::jacobi(4).inverse();
  for (const std::vector<int>& bad :
       {std::vector<int>{0, 1, 2}, {0, 1, 1, 2}, {0, 1, 2, 4}, {-1, 0, 1, 2}}) {
    const auto caught = formation::test::catch_precondition(
        [&] { (void)stabilize_single(a, with_pairing(pairing_choice::explicit_sigma, bad)); });
    EXPECT_TRUE(caught.thrown);
    EXPECT_EQ(caught.field, "pairing");
  }
  // a σ with another choice is a contradiction, not silently ignored
  EXPECT_TRUE(formation::test::catch_precondition([&] {
                (void)stabilize_single(a, with_pairing(pairing_choice::given, {1, 0, 2, 3}));
              }).thrown);
  EXPECT_TRUE(formation::test::catch_precondition([&] {
                (void)verify_single(a, cvector::Ones(4), std::vector<int>{0, 0, 1, 2});
              }).thrown);
  EXPECT_TRUE(formation::test::catch_precondition([&] {
                (void)matched_pairing(cmatrix::Ones(2, 3));
              }).thrown);
  stabilizer_options negative = with_pairing(pairing_choice::matched);
  negative.max_pairing_swaps = -1;
  EXPECT_EQ(formation::test::catch_precondition([&] { (void)stabilize_single(a, negative); }).field,
            "max_pairing_swaps");
}

}  // namespace

namespace {

TEST(PairedStabilizer, GivenPairingIsTodaysResult) {
  for (const transform& t : {transform::jacobi(7), transform::paper_hexagon(),
                             transform::jacobi(5).with_weights(cvector::Constant(5, {1.0, 2.0}))}) {
    const single_stabilizer today = expect_found(stabilize_single(t));
    const single_stabilizer given =
        expect_found(stabilize_single(t, with_pairing(pairing_choice::given)));
    const single_stabilizer identity = expect_found(stabilize_single(
        t, with_pairing(pairing_choice::explicit_sigma, identity_pairing(t.size()))));
    EXPECT_EQ(today.pairing, identity_pairing(t.size()));
    EXPECT_MATRIX_NEAR(given.d, today.d, 0.0);
    EXPECT_MATRIX_NEAR(identity.d, today.d, 0.0);
    EXPECT_EQ(given.ordering, today.ordering);
  }
}

TEST(PairedStabilizer, MatchedPairingStabilizesJacobiAndThePaperTransform) {
  for (const transform& t : {transform::jacobi(6), transform::jacobi(12), transform::jacobi(24),
                             transform::paper_hexagon()}) {
    SCOPED_TRACE("n = " + std::to_string(t.size()));
    const single_stabilizer s =
        expect_found(stabilize_single(t, with_pairing(pairing_choice::matched)));
    if (s.d.size() == 0) continue;
    ASSERT_TRUE(is_permutation(s.pairing, t.size()));
    EXPECT_FALSE(is_identity(s.pairing));
    EXPECT_TRUE(s.real);
    const cvector ev = reference_eigenvalues(k_z_of(t.inverse(), s.d, s.pairing));
    EXPECT_GT(ev.real().minCoeff(), 0.0);
    EXPECT_TRUE(s.verified.stable);
    EXPECT_TRUE(s.verified.certificate.certified);
    // the swaps keep a nearly matched pairing: within a factor e^{-n} of the maximum
    const double best = matched_pairing(t.inverse()).log_product;
    EXPECT_GT(log_pairing_product(t.inverse(), s.pairing), best - t.size());
  }
}

TEST(PairedStabilizer, MatchedPairingHasAFarSmallerTransientOnJacobi) {
  // With this sweep the given pairing peaks at about 13 (n = 12) and 40
  // (n = 24), the matched one below 2.5: a factor 3 leaves room for other D.
  for (const int n : {12, 24}) {
    SCOPED_TRACE("n = " + std::to_string(n));
    const transform t = transform::jacobi(n);
    const single_stabilizer given = expect_found(stabilize_single(t));
    const single_stabilizer matched =
        expect_found(stabilize_single(t, with_pairing(pairing_choice::matched)));
    if (given.d.size() == 0 || matched.d.size() == 0) continue;
    const double peak_given = transient_peak(k_z_of(t.inverse(), given.d, given.pairing));
    const double peak_matched = transient_peak(k_z_of(t.inverse(), matched.d, matched.pairing));
    EXPECT_LT(3.0 * peak_matched, peak_given) << peak_matched << " vs " << peak_given;
  }
}

TEST(PairedStabilizer, ExplicitPairingStabilizesThePermutedMatrix) {
  std::mt19937_64 rng(109);
  for (int trial = 0; trial < 10; ++trial) {
    const int n = 3 + trial;
    cmatrix phi = formation::test::random_cmatrix(rng, n, n);
    if (trial % 2 == 0) phi = cmatrix(phi.real().cast<complex>());
    phi.diagonal().array() += 2.0;
    const cmatrix a = phi.inverse();
    std::vector<int> sigma = identity_pairing(n);
    std::shuffle(sigma.begin(), sigma.end(), rng);
    const auto result = stabilize_single(a, with_pairing(pairing_choice::explicit_sigma, sigma));
    if (const auto* failure = std::get_if<no_stabilizer>(&result)) {
      // a zero diagonal of PA is the only proved impossibility here
      EXPECT_EQ(failure->kind, failure_kind::not_found) << failure->reason;
      continue;
    }
    const single_stabilizer& s = std::get<single_stabilizer>(result);
    EXPECT_EQ(s.pairing, sigma);
    EXPECT_GT(reference_eigenvalues(k_z_of(a, s.d, sigma)).real().minCoeff(), 0.0);
    const double tol = 1e-8 * s.verified.eigenvalues.cwiseAbs().maxCoeff();
    const cmatrix pa = pairing_matrix(sigma).cast<complex>() * a;
    EXPECT_SPECTRA_NEAR(s.verified.eigenvalues, reference_eigenvalues(s.d.asDiagonal() * pa), tol);
    EXPECT_SPECTRA_NEAR(s.verified.closed_loop_eigenvalues,
                        reference_eigenvalues(-k_z_of(a, s.d, sigma)), tol);
  }
}

TEST(PairedStabilizer, ZeroPairedDiagonalIsProvedImpossibleForThatPairing) {
  // A with A_{1,0} = A_{0,1} = 0: the swap pairing puts zeros on the diagonal of PA.
  cmatrix a(2, 2);
  a << 1.0, 0.0, 0.0, 2.0;
  const auto result = stabilize_single(a, with_pairing(pairing_choice::explicit_sigma, {1, 0}));
  ASSERT_TRUE(std::holds_alternative<no_stabilizer>(result));
  const no_stabilizer& failure = std::get<no_stabilizer>(result);
  EXPECT_EQ(failure.kind, failure_kind::proved_impossible);
  EXPECT_TRUE(formation::test::contains_any(failure.reason, {"pairing"})) << failure.reason;
}

// Φ = W T: the shortcut through T keeps the pairing, D = W·D_T with D_T
// real, and K_z = Φ⁻¹DP is T's own gain T⁻¹D_T P.
TEST(PairedStabilizer, WeightedTransformsKeepTheShortcutWithAPairing) {
  std::mt19937_64 rng(113);
  for (const int n : {6, 12}) {
    SCOPED_TRACE("n = " + std::to_string(n));
    const transform base = transform::jacobi(n);
    const cvector w = formation::test::random_cvector(rng, n);
    const transform weighted = base.with_weights(w);
    const auto options = with_pairing(pairing_choice::matched);
    const single_stabilizer s = expect_found(stabilize_single(weighted, options));
    if (s.d.size() == 0) continue;
    EXPECT_FALSE(is_identity(s.pairing));
    const cvector d_base = s.d.cwiseQuotient(w);
    EXPECT_LE(d_base.imag().cwiseAbs().maxCoeff(), 1e-12 * d_base.cwiseAbs().maxCoeff());
    const cmatrix k = k_z_of(weighted.inverse(), s.d, s.pairing);
    const cmatrix k_base = k_z_of(base.inverse(), d_base, s.pairing);
    EXPECT_MATRIX_NEAR(k, k_base, 1e-10 * k_base.norm());
    EXPECT_GT(reference_eigenvalues(k).real().minCoeff(), 0.0);
    EXPECT_TRUE(s.verified.stable);
    // the products |Φ⁻¹_{σ(k),k}| = |T⁻¹_{σ(k),k}| / |w_k|: the same maximisers
    const pairing_matches m_base = matched_pairing(base.inverse(), 8);
    const pairing_matches m = matched_pairing(weighted.inverse(), 8);
    EXPECT_EQ(std::set<std::vector<int>>(m.optima.begin(), m.optima.end()),
              std::set<std::vector<int>>(m_base.optima.begin(), m_base.optima.end()));
    // and the complex path on Φ directly (no shortcut) finds a pairing too
    stabilizer_options complex_options = options;
    complex_options.requested_field = field::complex_numbers;
    const single_stabilizer direct = expect_found(stabilize_single(weighted, complex_options));
    if (direct.d.size() == 0) continue;
    EXPECT_GT(reference_eigenvalues(k_z_of(weighted.inverse(), direct.d, direct.pairing))
                  .real()
                  .minCoeff(),
              0.0);
  }
}

TEST(PairedStabilizer, RateIsReachedWithAPairing) {
  stabilizer_options options = with_pairing(pairing_choice::matched);
  options.rate = 2.5;
  const transform t = transform::jacobi(10);
  const single_stabilizer s = expect_found(stabilize_single(t, options));
  if (s.d.size() == 0) return;
  EXPECT_NEAR(reference_eigenvalues(k_z_of(t.inverse(), s.d, s.pairing)).real().minCoeff(), 2.5,
              1e-8);
}

TEST(PairedStabilizer, ScoreIsAtLeastOneAndInfiniteWhenUnstable) {
  // normal K_z (A = I, D = diag(1, 2, 3)): P = K⁻¹, ‖P‖_F·min Re λ = √(1 + 1/4 + 1/9)
  const cmatrix a = cmatrix::Identity(3, 3);
  cvector d(3);
  d << 1.0, 2.0, 3.0;
  EXPECT_NEAR(pairing_score(a, d, identity_pairing(3)), std::sqrt(1.0 + 0.25 + 1.0 / 9.0), 1e-12);
  d(1) = -1.0;
  EXPECT_EQ(pairing_score(a, d, identity_pairing(3)), std::numeric_limits<double>::infinity());
}

// ‖P‖_F·min Re λ with P from the Kronecker form of KᴴP + PK = 2I,
// (I⊗Kᴴ + Kᵀ⊗I) vec P = vec 2I: independent of the Schur solver.
double kronecker_score(const cmatrix& k) {
  const Eigen::Index n = k.rows();
  const cmatrix id = cmatrix::Identity(n, n);
  cmatrix big(n * n, n * n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j) {
      cmatrix block = k(j, i) * id;
      if (i == j) block += k.adjoint();
      big.block(i * n, j * n, n, n) = block;
    }
  const cmatrix two = 2.0 * id;
  const cvector p = big.fullPivLu().solve(cvector(two.reshaped()));
  return p.norm() * reference_eigenvalues(k).real().minCoeff();
}

TEST(PairedStabilizer, MatchedIsNeverWorseThanGivenByTheScore) {
  std::mt19937_64 rng(131);
  std::normal_distribution<double> normal;
  for (int trial = 0; trial < 6; ++trial) {
    const int n = 6 + trial;
    cmatrix phi(n, n);
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = 0; j < n; ++j) phi(i, j) = normal(rng);
    const cmatrix a = phi.inverse();
    const single_stabilizer given = expect_found(stabilize_single(a));
    const single_stabilizer matched =
        expect_found(stabilize_single(a, with_pairing(pairing_choice::matched)));
    if (given.d.size() == 0 || matched.d.size() == 0) continue;
    const double s_given = kronecker_score(k_z_of(a, given.d, given.pairing));
    const double s_matched = kronecker_score(k_z_of(a, matched.d, matched.pairing));
    EXPECT_NEAR(pairing_score(a, matched.d, matched.pairing), s_matched, 1e-6 * s_matched);
    EXPECT_LE(s_matched, s_given * (1.0 + 1e-6)) << "n = " << n;
    EXPECT_GE(s_matched, 1.0 - 1e-9);
  }
}

TEST(PairedStabilizer, DoubleIntegratorCarriesThePairing) {
  double_options options;
  options.single.pairing = pairing_choice::matched;
  const transform t = transform::jacobi(8);
  const auto result = stabilize_double(t, options);
  ASSERT_TRUE(std::holds_alternative<double_stabilizer>(result))
      << std::get<no_stabilizer>(result).reason;
  const double_stabilizer& s = std::get<double_stabilizer>(result);
  const std::vector<int>& sigma = s.d1.pairing;
  ASSERT_TRUE(is_permutation(sigma, 8));
  EXPECT_FALSE(is_identity(sigma));
  const cmatrix a = t.inverse();
  // the closed loop [[0, I], [−A D₁ P, −A D₂ P]] assembled here
  cmatrix loop = cmatrix::Zero(16, 16);
  loop.topRightCorner(8, 8).setIdentity();
  loop.bottomLeftCorner(8, 8) = -k_z_of(a, s.d1.d, sigma);
  loop.bottomRightCorner(8, 8) = -k_z_of(a, s.d2, sigma);
  const cvector ev = reference_eigenvalues(loop);
  EXPECT_LT(ev.real().maxCoeff(), 0.0);
  const double tol = 1e-8 * ev.cwiseAbs().maxCoeff();
  EXPECT_SPECTRA_NEAR(s.verified.closed_loop_eigenvalues, ev, tol);
  // γ_min from σ = eig(D₁·PA) by the rule of docs/mathematics.md §3, computed here
  const cvector sig =
      reference_eigenvalues(s.d1.d.asDiagonal() * pairing_matrix(sigma).cast<complex>() * a);
  double g = 0.0;
  for (const complex x : sig)
    g = std::max(g, std::abs(x.imag()) / (std::abs(x) * std::sqrt(x.real())));
  EXPECT_NEAR(s.gamma_min, g, 1e-6 * (1.0 + g));
  ASSERT_TRUE(s.verified.gamma_min.has_value());
  EXPECT_NEAR(*s.verified.gamma_min, g, 1e-6 * (1.0 + g));
}

}  // namespace

namespace {

cvector line_start(int n) {
  cvector z(n);
  for (int i = 0; i < n; ++i) z(i) = complex(1.5 * i - 3.0, -4.0);
  return z;
}

single_stabilizer matched_with_rate(const transform& t, double rate) {
  stabilizer_options options = with_pairing(pairing_choice::matched);
  options.rate = rate;
  return std::get<single_stabilizer>(stabilize_single(t, options));
}

TEST(PairedDynamics, FieldsAgreeAcrossDomainsAndGainsAreTheDocumentedMatrices) {
  std::mt19937_64 rng(127);
  const desired_formation want = desired_formation::paper_hexagon(2.0);
  for (const transform& phi :
       {transform::jacobi(6), transform::paper_hexagon(),
        transform::jacobi(6).with_weights(formation::test::random_cvector(rng, 6))}) {
    for (const bool second_order : {false, true}) {
      std::vector<int> sigma = identity_pairing(6);
      std::shuffle(sigma.begin(), sigma.end(), rng);
      const cvector d = formation::test::random_cvector(rng, 6);
      std::optional<cvector> d2;
      if (second_order) d2 = formation::test::random_cvector(rng, 6);
      const formation_dynamics dyn(phi, d, want, avoidance_radii(1.0, 0.4), d2, sigma);
      EXPECT_EQ(dyn.pairing(), sigma);
      const cmatrix p = pairing_matrix(sigma).cast<complex>();
      EXPECT_MATRIX_NEAR(dyn.gain_z(), cmatrix(phi.inverse() * d.asDiagonal() * p), 1e-12);
      EXPECT_MATRIX_NEAR(dyn.gain_xi(), cmatrix(d.asDiagonal() * p * phi.inverse()), 1e-12);
      if (second_order) {
        EXPECT_MATRIX_NEAR(dyn.gain_z(true), cmatrix(phi.inverse() * d2->asDiagonal() * p), 1e-12);
      }
      const cvector e = formation::test::random_cvector(rng, 6);
      EXPECT_MATRIX_NEAR(dyn.apply_gain_z(e), cvector(dyn.gain_z() * e), 1e-12);
      EXPECT_MATRIX_NEAR(dyn.apply_gain_xi(e), cvector(dyn.gain_xi() * e), 1e-12);
      for (int trial = 0; trial < 5; ++trial) {
        const double t = formation::test::uniform(rng, 0.0, 10.0);
        const cvector z = want.desired(t).position + 0.5 * formation::test::random_cvector(rng, 6);
        cvector state_z = z, state_xi = phi.apply(z);
        if (second_order) {
          const cvector v = formation::test::random_cvector(rng, 6);
          state_z = cvector(12);
          state_z << z, v;
          state_xi = cvector(12);
          state_xi << phi.apply(z), phi.apply(v);
        }
        const cvector fz = dyn.field_z(t, state_z);
        cvector mapped = phi.matrix() * fz.head(6);
        if (second_order) {
          mapped = cvector(12);
          mapped << phi.matrix() * fz.head(6), phi.matrix() * fz.tail(6);
        }
        EXPECT_MATRIX_NEAR(dyn.field_xi(t, state_xi), mapped, 1e-9 * (1.0 + fz.norm()));
      }
    }
  }
  EXPECT_TRUE(formation::test::catch_precondition([] {
                const formation_dynamics bad(transform::jacobi(3), cvector::Ones(3),
                                             desired_formation::regular_polygon(3, 1.0),
                                             std::nullopt, std::nullopt, {0, 2, 2});
              }).thrown);
}

TEST(PairedSimulation, DomainsAgreeWithAvoidance) {
  const transform phi = transform::paper_hexagon();
  const single_stabilizer s = matched_with_rate(phi, 1.0);
  ASSERT_FALSE(is_identity(s.pairing));
  const formation_dynamics dyn(phi, s.d, desired_formation::paper_hexagon(2.0),
                               avoidance_radii(1.0, 0.4), std::nullopt, s.pairing);
  simulation_options options;
  options.duration = 20.0;
  options.sample_interval = 0.5;
  options.absolute_tolerance = options.relative_tolerance = 1e-10;
  const simulation_result in_z = simulate(dyn, {line_start(6), std::nullopt}, options);
  options.domain = simulation_domain::xi;
  const simulation_result in_xi = simulate(dyn, {line_start(6), std::nullopt}, options);
  ASSERT_EQ(in_z.samples.size(), in_xi.samples.size());
  for (std::size_t k = 0; k < in_z.samples.size(); ++k) {
    const cvector& a = in_z.samples[k].z;
    EXPECT_MATRIX_NEAR(in_xi.samples[k].z, a, 1e-6 * a.norm()) << "t = " << in_z.samples[k].t;
  }
  EXPECT_LT(in_z.summary.final_error, 1e-4);
  EXPECT_EQ(in_z.summary.collisions, 0);
}

// Without avoidance e = z − z_d obeys ė = −K_z e: e(t) = e^{−K_z t} e(0)
// with K_z = Φ⁻¹DP assembled here.
TEST(PairedSimulation, WithoutAvoidanceTheRunIsTheMatrixExponential) {
  const transform phi = transform::jacobi(12);
  const single_stabilizer s = matched_with_rate(phi, 1.0);
  const desired_formation want = desired_formation::regular_polygon(12, 1.0);
  const formation_dynamics dyn(phi, s.d, want, std::nullopt, std::nullopt, s.pairing);
  const cmatrix k = k_z_of(phi.inverse(), s.d, s.pairing);
  simulation_options options;
  options.duration = 8.0;
  options.sample_interval = 1.0;
  options.absolute_tolerance = options.relative_tolerance = 1e-11;
  for (const simulation_domain domain : {simulation_domain::z, simulation_domain::xi}) {
    options.domain = domain;
    const cvector z0 = line_start(12);
    const simulation_result run = simulate(dyn, {z0, std::nullopt}, options);
    const cvector e0 = z0 - want.desired(0.0).position;
    ASSERT_EQ(run.samples.size(), 9u);
    for (const simulation_sample& sample : run.samples) {
      const cvector expected = (-(k * sample.t)).exp() * e0;
      EXPECT_MATRIX_NEAR(cvector(sample.z - want.desired(sample.t).position), expected,
                         1e-7 * e0.norm())
          << "t = " << sample.t;
    }
  }
}

}  // namespace
