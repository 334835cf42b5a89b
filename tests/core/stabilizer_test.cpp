// Acceptance and property tests of the single-integrator stabilizer
// (docs/mathematics.md §3). Every verdict is re-derived here from the returned d with an
// eigenvalue solver the code under test does not use for it (the complex
// Schur form, see test_support.hpp), never taken from the result's own fields.
#include "formation/core/stabilizer.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <iomanip>
#include <numeric>
#include <random>
#include <set>
#include <sstream>
#include <vector>

#include "support/matrix_near.hpp"
#include "support/spectrum_match.hpp"
#include "support/test_support.hpp"

namespace {

using namespace formation::core;
using formation::test::reference_eigenvalues;

struct independent_check {
  bool stable = false;
  double eigenvalue_ratio = 0.0;
  double min_real_part = 0.0;
};

independent_check check(const cmatrix& inverse, const cvector& d) {
  const cvector ev = reference_eigenvalues(d.asDiagonal() * inverse);
  independent_check out;
  out.min_real_part = ev.real().minCoeff();
  out.eigenvalue_ratio = out.min_real_part / ev.cwiseAbs().maxCoeff();
  out.stable = out.min_real_part > 0.0;
  return out;
}

bool is_permutation_of_indices(const std::vector<int>& ordering, int n) {
  std::vector<int> sorted = ordering;
  std::sort(sorted.begin(), sorted.end());
  std::vector<int> expected(static_cast<std::size_t>(n));
  std::iota(expected.begin(), expected.end(), 0);
  return sorted == expected;
}

// The stabilizer, or an empty one (d.size() == 0) after recording a failure.
single_stabilizer expect_found(stabilization<single_stabilizer> result) {
  if (const auto* failure = std::get_if<no_stabilizer>(&result)) {
    ADD_FAILURE() << "no stabilizer (" << to_string(failure->kind) << "): " << failure->reason;
    return {};
  }
  return std::get<single_stabilizer>(std::move(result));
}

cmatrix gaussian(std::mt19937_64& rng, int n, bool complex_entries) {
  std::normal_distribution<double> normal;
  cmatrix m(n, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index i = 0; i < n; ++i) {
      m(i, j) = complex(normal(rng), complex_entries ? normal(rng) : 0.0);
    }
  }
  return m;
}

TEST(StabilizeSingle, JacobiUnitMassesUpTo64AreRealVerifiedAndKeepMargin) {
  for (int n = 2; n <= 64; ++n) {
    SCOPED_TRACE("n = " + std::to_string(n));
    const transform t = transform::jacobi(n);
    const single_stabilizer s = expect_found(stabilize_single(t));
    if (s.d.size() == 0) continue;
    EXPECT_TRUE(s.real);
    EXPECT_TRUE(is_real(s.d));
    EXPECT_TRUE(is_permutation_of_indices(s.ordering, n));
    const independent_check c = check(t.inverse(), s.d);
    EXPECT_TRUE(c.stable);
    EXPECT_TRUE(s.verified.stable);
    EXPECT_TRUE(s.verified.certificate.certified);
    EXPECT_GE(c.eigenvalue_ratio, 0.05);
    // A margin-maximising D makes the active eigenvalues cluster (nearly
    // defective): two eigen-solvers then agree on ρ to within about 0.5 %
    // only, while stability itself is proved by the certificate.
    EXPECT_NEAR(s.verified.eigenvalue_ratio, c.eigenvalue_ratio, 1e-2 * c.eigenvalue_ratio);
  }
}

TEST(StabilizeSingle, JacobiRandomMassesUpTo64AreRealAndVerified) {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> mass(0.2, 5.0);
  for (int n = 2; n <= 64; ++n) {
    SCOPED_TRACE("n = " + std::to_string(n));
    std::vector<double> masses(static_cast<std::size_t>(n));
    for (double& m : masses) m = mass(rng);
    const transform t = transform::jacobi(n, masses);
    const single_stabilizer s = expect_found(stabilize_single(t));
    if (s.d.size() == 0) continue;
    EXPECT_TRUE(s.real);
    EXPECT_TRUE(check(t.inverse(), s.d).stable);
    EXPECT_TRUE(s.verified.stable);
  }
}

TEST(StabilizeSingle, PaperHexagonGetsARealVerifiedStabilizerDespiteVanishingMinors) {
  // Φ⁻¹ of eq (phi) has det A_2 = det A_3 = det A_4 = 0 (transform_analysis
  // tests show it by hand), so the natural order of Algorithm 1 cannot work.
  const transform t = transform::paper_hexagon();
  const single_stabilizer s = expect_found(stabilize_single(t));
  ASSERT_EQ(s.d.size(), 6);
  EXPECT_TRUE(s.real);
  EXPECT_TRUE(is_permutation_of_indices(s.ordering, 6));
  EXPECT_TRUE(check(t.inverse(), s.d).stable);
  EXPECT_TRUE(s.verified.stable);
  EXPECT_TRUE(s.verified.certificate.certified);
}

TEST(StabilizeSingle, VerificationIsRecomputedFromTheFinalD) {
  const transform t = transform::jacobi(9);
  const single_stabilizer s = expect_found(stabilize_single(t));
  ASSERT_EQ(s.d.size(), 9);
  // clustered eigenvalues (see above): compare to a tolerance of 1e-6·max|λ|
  const double tol = 1e-6 * s.verified.eigenvalues.cwiseAbs().maxCoeff();
  EXPECT_SPECTRA_NEAR(s.verified.eigenvalues, reference_eigenvalues(s.d.asDiagonal() * t.inverse()),
                      tol);
  // closed loop of ż_e = −Φ⁻¹D z_e: the negated spectrum of DΦ⁻¹
  EXPECT_SPECTRA_NEAR(s.verified.closed_loop_eigenvalues,
                      reference_eigenvalues(-(t.inverse() * s.d.asDiagonal())), tol);
  EXPECT_SPECTRA_NEAR(s.verified.closed_loop_eigenvalues, cvector(-s.verified.eigenvalues), tol);
  EXPECT_NEAR(s.verified.min_real_part, s.verified.eigenvalues.real().minCoeff(), 0.0);
}

// 200 real and 200 complex Gaussian Φ, n = 2..40: every one found and
// verified; the median margin for n = 31..40 is at least 1e-7.
TEST(StabilizeSingle, RandomGaussianTransformsAreAllStabilized) {
  std::mt19937_64 rng(7);
  std::vector<double> margins_31_40;
  std::vector<double> real_31_40;
  std::vector<double> complex_31_40;
  int certified = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const bool complex_entries = trial % 2 == 1;
    const int n = 2 + (trial / 2) % 39;  // each n = 2..40 about five times per field
    SCOPED_TRACE("trial " + std::to_string(trial) + ", n = " + std::to_string(n) +
                 (complex_entries ? ", complex" : ", real"));
    const transform t = transform::from_matrix(gaussian(rng, n, complex_entries));
    const single_stabilizer s = expect_found(stabilize_single(t));
    if (s.d.size() == 0) continue;
    const independent_check c = check(t.inverse(), s.d);
    EXPECT_TRUE(c.stable) << "min Re = " << c.min_real_part;
    EXPECT_TRUE(s.verified.stable);
    EXPECT_EQ(s.real, !complex_entries);
    if (s.verified.certificate.certified) ++certified;
    if (n >= 31) {
      margins_31_40.push_back(c.eigenvalue_ratio);
      (complex_entries ? complex_31_40 : real_31_40).push_back(c.eigenvalue_ratio);
    }
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
  };
  ASSERT_FALSE(margins_31_40.empty());
  auto scientific = [](double v) {
    std::ostringstream out;
    out << std::scientific << std::setprecision(3) << v;
    return out.str();
  };
  RecordProperty("lyapunov_certified_of_400", certified);
  RecordProperty("median_rho_n31_40", scientific(median(margins_31_40)));
  RecordProperty("median_rho_n31_40_real", scientific(median(real_31_40)));
  RecordProperty("median_rho_n31_40_complex", scientific(median(complex_31_40)));
  EXPECT_GE(median(margins_31_40), 1e-7);
}

TEST(StabilizeSingle, SwapMatrixIsProvedImpossibleByTheTrace) {
  cmatrix a(2, 2);
  a << 0, 1, 1, 0;
  const auto result = stabilize_single(a);
  const auto* failure = std::get_if<no_stabilizer>(&result);
  ASSERT_NE(failure, nullptr);
  EXPECT_EQ(failure->kind, failure_kind::proved_impossible);
  EXPECT_NE(failure->reason.find("trace"), std::string::npos) << failure->reason;
}

TEST(StabilizeSingle, EveryZeroDiagonalMatrixIsProvedImpossible) {
  std::mt19937_64 rng(99);
  for (int n = 2; n <= 30; ++n) {
    for (const bool complex_entries : {false, true}) {
      cmatrix a = gaussian(rng, n, complex_entries);
      a.diagonal().setZero();
      const auto result = stabilize_single(a);
      const auto* failure = std::get_if<no_stabilizer>(&result);
      ASSERT_NE(failure, nullptr) << "n = " << n;
      EXPECT_EQ(failure->kind, failure_kind::proved_impossible);
      EXPECT_NE(failure->reason.find("trace"), std::string::npos);
    }
  }
}

// A numerically singular A is not a proof: the exact matrix might have a
// stabilizer. The answer is "not found", with the condition number.
TEST(StabilizeSingle, NumericallySingularInverseIsNotFoundNotProved) {
  cmatrix a(3, 3);
  a << 1, 2, 3, 2, 4, 6, 1, 0, 1;  // row 2 = 2 × row 1
  const auto result = stabilize_single(a);
  const auto* failure = std::get_if<no_stabilizer>(&result);
  ASSERT_NE(failure, nullptr);
  EXPECT_EQ(failure->kind, failure_kind::not_found);
  EXPECT_NE(failure->reason.find("singular to working precision"), std::string::npos)
      << failure->reason;
}

// Singular by its zero pattern: every permutation meets a zero entry, so
// the determinant of the stored matrix is exactly 0 — a proof.
TEST(StabilizeSingle, StructurallySingularInverseIsProvedImpossible) {
  cmatrix a(3, 3);
  a << 1, 2, 3, 0, 0, 5, 0, 0, 7;  // rows 2 and 3 live in column 3 only
  const auto result = stabilize_single(a);
  const auto* failure = std::get_if<no_stabilizer>(&result);
  ASSERT_NE(failure, nullptr);
  EXPECT_EQ(failure->kind, failure_kind::proved_impossible);
  EXPECT_NE(failure->reason.find("zero pattern"), std::string::npos) << failure->reason;
}

// Φ = [[0, 1], [1, −1e-14]] has condition number 1; its inverse is
// [[1e-14, 1], [1, 0]] up to rounding. A tiny diagonal entry is not zero:
// D = diag(1, −a₁₁²/8) gives trace a₁₁ and determinant a₁₁²/8, so both
// eigenvalues a₁₁(1 ± 1/√2)/2 are real and positive. The search must find
// a stabilizer, checked here from the 2×2 characteristic polynomial.
TEST(StabilizeSingle, ATinyDiagonalIsNotAProofOfImpossibility) {
  cmatrix phi(2, 2);
  phi << 0.0, 1.0, 1.0, -1e-14;
  const transform t = transform::from_matrix(phi);
  const single_stabilizer s = expect_found(stabilize_single(t));
  const cmatrix m = s.d.asDiagonal() * t.inverse();
  const complex trace = m.trace();
  const complex det = m.determinant();
  const complex root = std::sqrt(trace * trace - 4.0 * det);
  for (const complex lambda : {(trace + root) / 2.0, (trace - root) / 2.0}) {
    EXPECT_GT(lambda.real(), 0.0) << lambda;
  }
  EXPECT_TRUE(s.verified.stable);
}

TEST(StabilizeSingle, RequestedRateScalesDWithoutChangingTheMargin) {
  const transform t = transform::jacobi(8);
  const single_stabilizer plain = expect_found(stabilize_single(t));
  stabilizer_options options;
  options.rate = 2.5;
  const single_stabilizer fast = expect_found(stabilize_single(t, options));
  ASSERT_EQ(fast.d.size(), 8);
  const independent_check c = check(t.inverse(), fast.d);
  EXPECT_NEAR(c.min_real_part, 2.5, 1e-6);
  EXPECT_NEAR(c.eigenvalue_ratio, check(t.inverse(), plain.d).eigenvalue_ratio, 1e-6);
  // D = c·D_plain for one c > 0: the construction is deterministic
  const double ratio = fast.d(0).real() / plain.d(0).real();
  EXPECT_GT(ratio, 0.0);
  EXPECT_MATRIX_NEAR(fast.d, cvector(ratio * plain.d),
                     1e-9 * plain.d.cwiseAbs().maxCoeff() * ratio);
}

// The polish of docs/stabilizers.md §2 raises ρ well past the search's D
// (measured: 0.117 → 0.143 at n = 12, 0.087 → 0.118 at 20, 0.076 → 0.127
// at 30), read by the test's own eigen-solver; a wrong-signed or missing
// gradient leaves it where the search stopped.
TEST(StabilizeSingle, ThePolishRaisesTheRatioOfJacobiChains) {
  for (const int n : {12, 20, 30}) {
    SCOPED_TRACE("n = " + std::to_string(n));
    const transform t = transform::jacobi(n);
    stabilizer_options unpolished;
    unpolished.polish = false;
    const single_stabilizer before = expect_found(stabilize_single(t, unpolished));
    const single_stabilizer after = expect_found(stabilize_single(t));
    ASSERT_EQ(before.d.size(), n);
    ASSERT_EQ(after.d.size(), n);
    const independent_check start = check(t.inverse(), before.d);
    const independent_check end = check(t.inverse(), after.d);
    EXPECT_TRUE(end.stable);
    EXPECT_GT(end.eigenvalue_ratio, 1.15 * start.eigenvalue_ratio);
    EXPECT_NEAR(after.verified.eigenvalue_ratio, end.eigenvalue_ratio, 1e-6 * end.eigenvalue_ratio);
  }
}

TEST(StabilizeSingle, ComplexFieldOnRequestAndForComplexTransforms) {
  const transform real_t = transform::jacobi(7);
  stabilizer_options options;
  options.requested_field = field::complex_numbers;
  const single_stabilizer s = expect_found(stabilize_single(real_t, options));
  ASSERT_EQ(s.d.size(), 7);
  EXPECT_TRUE(check(real_t.inverse(), s.d).stable);

  std::mt19937_64 rng(5);
  const transform weighted = real_t.with_weights(formation::test::random_cvector(rng, 7));
  const single_stabilizer w = expect_found(stabilize_single(weighted));
  ASSERT_EQ(w.d.size(), 7);
  EXPECT_FALSE(w.real);
  EXPECT_TRUE(check(weighted.inverse(), w.d).stable);
}

TEST(StabilizeSingle, RealFieldIsRefusedForAComplexTransform) {
  std::mt19937_64 rng(3);
  const transform t = transform::from_matrix(gaussian(rng, 5, true));
  stabilizer_options options;
  options.requested_field = field::real_numbers;
  const auto caught =
      formation::test::catch_precondition([&] { (void)stabilize_single(t, options); });
  EXPECT_TRUE(caught.thrown);
  EXPECT_EQ(caught.field, "field");
}

TEST(StabilizeSingle, BadOptionsAndShapesArePreconditionErrors) {
  const transform t = transform::jacobi(4);
  for (const double rate : {0.0, -1.0, std::numeric_limits<double>::infinity()}) {
    stabilizer_options options;
    options.rate = rate;
    const auto caught =
        formation::test::catch_precondition([&] { (void)stabilize_single(t, options); });
    EXPECT_TRUE(caught.thrown) << "rate " << rate;
    EXPECT_EQ(caught.field, "rate");
  }
  const auto not_square = formation::test::catch_precondition(
      [] { (void)stabilize_single(cmatrix(cmatrix::Ones(2, 3))); });
  EXPECT_TRUE(not_square.thrown);
  cmatrix with_nan = cmatrix::Identity(3, 3);
  with_nan(1, 2) = std::numeric_limits<double>::quiet_NaN();
  const auto non_finite =
      formation::test::catch_precondition([&] { (void)stabilize_single(with_nan); });
  EXPECT_TRUE(non_finite.thrown);
}

// Weights re-parametrise D (docs/mathematics.md §1): DΦ_w⁻¹ = D T⁻¹ W⁻¹ is similar to
// W⁻¹D T⁻¹, so D' = W D stabilizes Φ_w = W T exactly when D stabilizes T.
TEST(StabilizeSingle, PropertyWeightsReparametriseD) {
  std::mt19937_64 rng(11);
  for (int n = 2; n <= 12; ++n) {
    const transform t = transform::jacobi(n);
    const single_stabilizer s = expect_found(stabilize_single(t));
    if (s.d.size() == 0) continue;
    const cvector w = formation::test::random_cvector(rng, n);
    const transform weighted = t.with_weights(w);
    const cvector dw = w.cwiseProduct(s.d);
    const cvector expected = reference_eigenvalues(s.d.asDiagonal() * t.inverse());
    EXPECT_SPECTRA_NEAR(reference_eigenvalues(dw.asDiagonal() * weighted.inverse()), expected,
                        1e-6 * expected.cwiseAbs().maxCoeff());
  }
}

// A symmetric permutation is a similarity (docs/mathematics.md §3): the stabilizer found
// for P A Pᵀ, mapped back by Pᵀ D′ P, stabilizes A.
TEST(StabilizeSingle, PropertySymmetricPermutationCarriesTheStabilizer) {
  std::mt19937_64 rng(13);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 3 + trial % 10;
    const cmatrix a = gaussian(rng, n, trial % 3 == 0).inverse();
    std::vector<int> perm(static_cast<std::size_t>(n));
    std::iota(perm.begin(), perm.end(), 0);
    std::shuffle(perm.begin(), perm.end(), rng);
    Eigen::PermutationMatrix<Eigen::Dynamic> p(n);
    for (int i = 0; i < n; ++i) p.indices()(i) = perm[static_cast<std::size_t>(i)];
    const cmatrix permuted = p * a * p.transpose();
    const single_stabilizer s = expect_found(stabilize_single(permuted));
    if (s.d.size() == 0) continue;
    const cvector back = p.transpose() * s.d;
    EXPECT_TRUE(check(a, back).stable) << "trial " << trial;
  }
}

}  // namespace

namespace {

// docs/mathematics.md §3 sign rule: for real A, sign(d_{π_k}) = sign(s_k), where s_k is
// the k-th pivot of P A Pᵀ along the returned ordering π (computed here from
// determinants of the permuted leading blocks, independently of the code).
TEST(StabilizeSingle, PropertyRealDFollowsThePivotSigns) {
  std::mt19937_64 rng(17);
  for (int trial = 0; trial < 30; ++trial) {
    const int n = 2 + trial % 12;
    const cmatrix a = trial % 2 == 0 ? transform::jacobi(n).inverse()
                                     : cmatrix(gaussian(rng, n, false).inverse());
    const single_stabilizer s = expect_found(stabilize_single(a));
    if (s.d.size() == 0) continue;
    ASSERT_TRUE(s.real);
    complex previous = 1.0;
    for (int k = 1; k <= n; ++k) {
      const std::vector<int> head(s.ordering.begin(), s.ordering.begin() + k);
      const complex minor = formation::test::reference_determinant(a(head, head));
      const double pivot = (minor / previous).real();
      previous = minor;
      const double d = s.d(s.ordering[static_cast<std::size_t>(k - 1)]).real();
      EXPECT_GT(pivot * d, 0.0) << "trial " << trial << ", step " << k;
    }
  }
}

}  // namespace

namespace {

// A weighted transform Φ = W·T with real T is stabilized through T on the
// real path and re-weighted: D = W·D_T, complex, with D_T = W⁻¹D real.
TEST(StabilizeSingle, WeightedTransformsReuseTheRealStabilizerOfTheirBase) {
  std::mt19937_64 rng(23);
  for (int n = 2; n <= 20; ++n) {
    const transform base = transform::jacobi(n);
    const cvector w = formation::test::random_cvector(rng, n);
    const transform weighted = base.with_weights(w);
    const single_stabilizer s = expect_found(stabilize_single(weighted));
    if (s.d.size() == 0) continue;
    EXPECT_FALSE(s.real);
    const cvector d_base = s.d.cwiseQuotient(w);
    EXPECT_LE(d_base.imag().cwiseAbs().maxCoeff(), 1e-12 * d_base.cwiseAbs().maxCoeff());
    EXPECT_TRUE(check(base.inverse(), cvector(d_base.real().cast<complex>())).stable);
    EXPECT_TRUE(check(weighted.inverse(), s.d).stable) << "n = " << n;
    EXPECT_TRUE(s.verified.certificate.certified) << "n = " << n;
    EXPECT_TRUE(searches_in_real_arithmetic(weighted));
  }
}

// What a cost model reads: real arithmetic for a real Φ and for a weighted
// real base, complex for a complex Φ or when the complex field is asked for.
TEST(StabilizeSingle, TheArithmeticOfTheSearchIsKnownBeforeItRuns) {
  std::mt19937_64 rng(31);
  const transform chain = transform::jacobi(6);
  EXPECT_TRUE(searches_in_real_arithmetic(chain));
  EXPECT_TRUE(
      searches_in_real_arithmetic(chain.with_weights(formation::test::random_cvector(rng, 6))));
  stabilizer_options complex_field;
  complex_field.requested_field = field::complex_numbers;
  EXPECT_FALSE(searches_in_real_arithmetic(chain, complex_field));
  const transform dense = transform::from_matrix(gaussian(rng, 6, true));
  EXPECT_FALSE(searches_in_real_arithmetic(dense));
  EXPECT_FALSE(searches_in_real_arithmetic(dense.with_weights(cvector::Ones(6))));
}

}  // namespace

namespace {

// Above unit_step_first_above the unit-step D is tried first. For the
// Jacobi chain started with the last agent it works (Φ⁻¹ is triangular but
// for its last row, with positive diagonal, transform.hpp): D is 1 but for
// its last entry, real, and its margin is checked independently here.
TEST(StabilizeSingle, LastAgentFirstJacobiGetsTheUnitStepDUpTo200) {
  for (const int n : {65, 100, 200}) {
    SCOPED_TRACE("n = " + std::to_string(n));
    const transform t = transform::jacobi(n, {}, transform::last_agent_first(n));
    const single_stabilizer s = expect_found(stabilize_single(t));
    if (s.d.size() == 0) continue;
    EXPECT_TRUE(s.real);
    for (Eigen::Index k = 0; k + 1 < n; ++k) EXPECT_NEAR(s.d(k).real(), s.d(0).real(), 1e-12);
    EXPECT_GT(s.d(0).real(), 0.0);  // the pivots √μ_k are positive
    EXPECT_LT(std::abs(s.d(n - 1)), 0.5 * std::abs(s.d(0)));
    const independent_check c = check(t.inverse(), s.d);
    EXPECT_TRUE(c.stable);
    EXPECT_GT(c.eigenvalue_ratio, 0.1);  // docs/performance.md: 0.151 at n = 100, 0.130 at 200
    EXPECT_TRUE(s.verified.certificate.certified);
  }
}

// The paper's chain order defeats the unit-step D (its Φ⁻¹ is Hessenberg
// with a large subdiagonal); the level D takes over, without the greedy
// search: the even indices in one level with d_i a_ii equal, the odd ones
// in a slower one, the same c times their Schur complement's pivots,
// computed here. The eigenvalue ratio is far
// above the greedy search's 4.2e-7 at n = 200 (docs/performance.md), and
// the result is checked independently and certified.
TEST(StabilizeSingle, ThePapersJacobiChainAboveTheUnitStepThresholdGetsTheLevelD) {
  for (const int n : {unit_step_first_above + 4, 100, 101, 200}) {
    SCOPED_TRACE("n = " + std::to_string(n));
    const transform t = transform::jacobi(n);
    stabilizer_options options;
    options.before_search = [](int, bool, search_kind) { FAIL() << "a search was reached"; };
    options.search_after_levels = [](int, bool, search_kind) { return false; };
    bool levels_announced = false;
    options.before_levels = [&](int agents, bool real) { levels_announced = agents == n && real; };
    const single_stabilizer s = expect_found(stabilize_single(t, options));
    if (s.d.size() == 0) continue;
    EXPECT_TRUE(levels_announced);
    EXPECT_TRUE(s.real);
    const cmatrix& a = t.inverse();
    std::vector<int> fast, slow;
    for (int i = 0; i < n; ++i) (i % 2 == 0 ? fast : slow).push_back(i);
    const cmatrix schur =
        a(slow, slow) - a(slow, fast) * a(fast, fast).fullPivLu().solve(cmatrix(a(fast, slow)));
    const complex unit = s.d(fast[0]) * a(fast[0], fast[0]);
    for (const int i : fast) EXPECT_NEAR(std::abs(s.d(i) * a(i, i) - unit), 0.0, 1e-9);
    const complex c = s.d(slow[0]) * schur(0, 0) / unit;
    EXPECT_GT(c.real(), 0.0);
    EXPECT_LT(c.real(), 1.0);
    for (std::size_t p = 0; p < slow.size(); ++p) {
      const auto q = static_cast<Eigen::Index>(p);
      EXPECT_NEAR(std::abs(s.d(slow[p]) * schur(q, q) / unit - c), 0.0, 1e-9);
    }
    const independent_check check_result = check(a, s.d);
    EXPECT_TRUE(check_result.stable);
    EXPECT_GT(check_result.eigenvalue_ratio, 0.01);
    EXPECT_TRUE(s.verified.certificate.certified);
  }
}

// After a level D the component search is asked first (a Jacobi chain's
// Φ⁻¹ has structural zeros) and, when it finds a D, the greedy search is
// not asked; vetoed, the greedy search is asked in its place up to
// level_search_up_to. A search's D is kept only when its ρ is larger.
TEST(StabilizeSingle, TheSearchAfterALevelDKeepsTheLargerRatio) {
  for (const int n : {unit_step_first_above + 4, level_search_up_to + 1}) {
    SCOPED_TRACE("n = " + std::to_string(n));
    const transform t = transform::jacobi(n);
    stabilizer_options levels_only;
    levels_only.polish = false;
    levels_only.search_after_levels = [](int, bool, search_kind) { return false; };
    const single_stabilizer level_d = expect_found(stabilize_single(t, levels_only));
    for (const bool components_allowed : {true, false}) {
      SCOPED_TRACE(components_allowed ? "components allowed" : "components vetoed");
      stabilizer_options both = levels_only;
      std::vector<search_kind> asked;
      both.search_after_levels = [&](int agents, bool real, search_kind kind) {
        asked.push_back(kind);
        EXPECT_EQ(agents, n);
        EXPECT_TRUE(real);
        return components_allowed || kind == search_kind::greedy;
      };
      const single_stabilizer best = expect_found(stabilize_single(t, both));
      if (level_d.d.size() == 0 || best.d.size() == 0) continue;
      std::vector<search_kind> expected{search_kind::components};
      if (!components_allowed && n <= level_search_up_to) expected.push_back(search_kind::greedy);
      EXPECT_EQ(asked, expected);
      const double level_ratio = check(t.inverse(), level_d.d).eigenvalue_ratio;
      const independent_check c = check(t.inverse(), best.d);
      EXPECT_TRUE(c.stable);
      EXPECT_GE(c.eigenvalue_ratio, level_ratio * (1.0 - 1e-6));
      // A D the component search found beats the level D by far here.
      if (components_allowed) {
        EXPECT_GT(c.eigenvalue_ratio, 1.2 * level_ratio);
      }
    }
  }
}

}  // namespace
