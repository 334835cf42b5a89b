// Double integrator (docs/mathematics.md §2–3): the complex-quadratic Hurwitz test, the
// γ_min rule, the 2n×2n closed loop, verify_double and stabilize_double.
//
// The ground truth throughout is the roots of λ² + aλ + b computed with the
// quadratic formula (std::sqrt of a complex number) in this file, or the
// eigenvalues of a closed loop assembled here and handed to Eigen's
// ComplexEigenSolver; never numbers printed by the code under test.
#include "formation/core/double_integrator.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <random>
#include <sstream>
#include <variant>

#include "formation/core/transform.hpp"
#include "support/matrix_near.hpp"
#include "support/spectrum_match.hpp"
#include "support/test_support.hpp"

namespace {

using namespace formation::core;
using namespace formation::test;

struct roots2 {
  cplx r1;
  cplx r2;
  [[nodiscard]] double max_real() const { return std::max(r1.real(), r2.real()); }
  [[nodiscard]] double scale() const { return std::max(std::abs(r1), std::abs(r2)); }
  [[nodiscard]] bool hurwitz() const { return max_real() < 0.0; }
  // Within `rel` (relative to the roots' size) of the imaginary axis.
  [[nodiscard]] bool near_boundary(double rel) const {
    return std::abs(max_real()) <= rel * std::max(scale(), 1e-300);
  }
};

// Roots of λ² + aλ + b by the quadratic formula, in the cancellation-free
// form: q = −(a + s)/2 with the square root s chosen so that |a + s| is
// largest, r1 = q, r2 = b/q.
roots2 quadratic_roots(cplx a, cplx b) {
  cplx s = std::sqrt(a * a - 4.0 * b);
  if (std::real(std::conj(a) * s) < 0.0) s = -s;
  const cplx q = -(a + s) / 2.0;
  if (q == cplx(0.0, 0.0)) return {q, q};  // a = 0 and b = 0
  return {q, b / q};
}

// γ_min of docs/mathematics.md §3 for one σ, written out independently.
double gamma_min_formula(cplx sigma) {
  if (sigma.real() <= 0.0) return std::numeric_limits<double>::infinity();
  return std::abs(sigma.imag()) / (std::abs(sigma) * std::sqrt(sigma.real()));
}

// The paper's (wrong) inequality (ineqprf): Re σ³ / (Im σ² (1 − Re σ)) > 1/γ².
bool paper_ineqprf(cplx sigma, double gamma) {
  const double re = sigma.real();
  const double im = sigma.imag();
  return re * re * re / (im * im * (1.0 - re)) > 1.0 / (gamma * gamma);
}

// Truth for the mode σ with D₂ = γD₁: both roots of λ² + γσλ + σ in Re < 0.
roots2 mode_roots(cplx sigma, double gamma) { return quadratic_roots(gamma * sigma, sigma); }

cplx random_sigma(std::mt19937_64& rng) {
  std::uniform_int_distribution<int> pick(0, 9);
  const int kind = pick(rng);
  if (kind == 0) return {0.0, uniform(rng, -3.0, 3.0)};  // Re σ = 0
  if (kind == 1) return {uniform(rng, 0.01, 3.0), 0.0};  // real σ: γ_min = 0
  return {uniform(rng, -1.0, 3.0), uniform(rng, -3.0, 3.0)};
}

// A matrix A and a diagonal d1 with spectrum(D₁A) = sigma: D₁A = S T S⁻¹ for
// an upper-triangular T with diagonal σ and a well-conditioned random S.
struct prescribed_system {
  Eigen::MatrixXcd a;
  Eigen::VectorXcd d1;
};
prescribed_system with_spectrum(std::mt19937_64& rng, const Eigen::VectorXcd& sigma) {
  const Eigen::Index n = sigma.size();
  Eigen::MatrixXcd t = Eigen::MatrixXcd::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    t(i, i) = sigma(i);
    for (Eigen::Index j = i + 1; j < n; ++j) t(i, j) = 0.3 * random_complex(rng);
  }
  const Eigen::MatrixXcd s = Eigen::MatrixXcd::Identity(n, n) + 0.3 * random_cmatrix(rng, n, n);
  Eigen::VectorXcd d1(n);
  for (Eigen::Index i = 0; i < n; ++i)
    d1(i) = std::polar(uniform(rng, 0.5, 2.0), uniform(rng, -3.0, 3.0));
  const Eigen::MatrixXcd m = s * t * s.inverse();
  return {d1.cwiseInverse().asDiagonal() * m, d1};
}

// [[0, I], [−A D₁, −A D₂]] assembled here, independently of the library.
Eigen::MatrixXcd closed_loop_by_hand(const Eigen::MatrixXcd& a, const Eigen::VectorXcd& d1,
                                     const Eigen::VectorXcd& d2) {
  const Eigen::Index n = a.rows();
  Eigen::MatrixXcd m = Eigen::MatrixXcd::Zero(2 * n, 2 * n);
  m.topRightCorner(n, n) = Eigen::MatrixXcd::Identity(n, n);
  m.bottomLeftCorner(n, n) = -(a * d1.asDiagonal());
  m.bottomRightCorner(n, n) = -(a * d2.asDiagonal());
  return m;
}

// ------------------------------------------------------ quadratic_is_hurwitz

TEST(QuadraticIsHurwitz, AgreesWithTheRootsForRandomCoefficients) {
  std::mt19937_64 rng(1001);
  int checked = 0;
  int stable = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const double scale_a = std::pow(10.0, uniform(rng, -2.0, 2.0));
    const double scale_b = std::pow(10.0, uniform(rng, -2.0, 2.0));
    cplx a = scale_a * random_complex(rng, -2.0, 2.0);
    cplx b = scale_b * random_complex(rng, -2.0, 2.0);
    if (trial % 10 == 0) {  // real coefficients: Hurwitz iff a > 0 and b > 0
      a = a.real();
      b = b.real();
    }
    const roots2 r = quadratic_roots(a, b);
    if (r.near_boundary(1e-9)) continue;
    ++checked;
    stable += r.hurwitz() ? 1 : 0;
    ASSERT_EQ(quadratic_is_hurwitz(a, b), r.hurwitz())
        << "a = " << a << ", b = " << b << ", roots " << r.r1 << ", " << r.r2;
  }
  EXPECT_GT(checked, 19000);
  EXPECT_GT(stable, 1000);  // both outcomes are well represented
  EXPECT_GT(checked - stable, 1000);
}

TEST(QuadraticIsHurwitz, HandCheckedCases) {
  EXPECT_TRUE(quadratic_is_hurwitz(3.0, 2.0));    // (λ+1)(λ+2)
  EXPECT_FALSE(quadratic_is_hurwitz(-3.0, 2.0));  // (λ−1)(λ−2)
  EXPECT_FALSE(quadratic_is_hurwitz(1.0, -2.0));  // (λ+2)(λ−1)
  // (λ + 1 − i)(λ + 2 + 3i) = λ² + (3+2i)λ + (5+i): roots −1+i, −2−3i.
  EXPECT_TRUE(quadratic_is_hurwitz(cplx(3.0, 2.0), cplx(5.0, 1.0)));
  // (λ − 1 − i)(λ + 2 + 3i) = λ² + (1+2i)λ + (1−5i): a root 1+i.
  EXPECT_FALSE(quadratic_is_hurwitz(cplx(1.0, 2.0), cplx(1.0, -5.0)));
}

// ------------------------------------------------------------- γ_min rule

TEST(GammaMin, MatchesTheFormulaAndTakesTheWorstMode) {
  Eigen::VectorXcd sigma(3);
  sigma << cplx(1.0, 1.0), cplx(2.0, -3.0), cplx(0.5, 0.0);
  // By hand: 1/(√2·1) = 0.7071…, 3/(√13·√2) = 0.5883…, 0.
  const double expected = std::max(
      {gamma_min_formula(sigma(0)), gamma_min_formula(sigma(1)), gamma_min_formula(sigma(2))});
  EXPECT_NEAR(expected, 1.0 / std::sqrt(2.0), 1e-15);
  EXPECT_NEAR(gamma_min(sigma), expected, 1e-14);
  Eigen::VectorXcd real_sigma(2);
  real_sigma << 1.0, 4.0;
  EXPECT_EQ(gamma_min(real_sigma), 0.0);
  sigma(2) = cplx(-0.1, 0.5);  // one mode no γ can fix
  EXPECT_TRUE(std::isinf(gamma_min(sigma)));
  sigma(2) = cplx(0.0, 0.5);
  EXPECT_TRUE(std::isinf(gamma_min(sigma)));
}

TEST(GammaMin, GammaAboveGammaMinIffBothRootsAreStable) {
  std::mt19937_64 rng(2002);
  int checked = 0;
  int stable = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const cplx sigma = random_sigma(rng);
    double gamma = uniform(rng, 0.01, 5.0);
    const double g0 = gamma_min_formula(sigma);
    if (trial % 2 == 0 && std::isfinite(g0) && g0 > 0.0) {
      // Near the boundary: γ = γ_min (1 ± 10^u), u ∈ [−8, −1].
      const double eps = std::pow(10.0, uniform(rng, -8.0, -1.0));
      gamma = g0 * (trial % 4 == 0 ? 1.0 + eps : 1.0 - eps);
    }
    const roots2 r = mode_roots(sigma, gamma);
    if (r.near_boundary(1e-9)) continue;
    ++checked;
    stable += r.hurwitz() ? 1 : 0;
    Eigen::VectorXcd one(1);
    one << sigma;
    ASSERT_EQ(gamma > gamma_min(one), r.hurwitz())
        << "sigma = " << sigma << ", gamma = " << gamma << ", gamma_min = " << gamma_min(one)
        << ", roots " << r.r1 << ", " << r.r2;
    ASSERT_EQ(quadratic_is_hurwitz(gamma * sigma, sigma), r.hurwitz())
        << "sigma = " << sigma << ", gamma = " << gamma;
  }
  EXPECT_GT(checked, 18000);
  EXPECT_GT(stable, 2000);
  EXPECT_GT(checked - stable, 2000);
}

TEST(GammaMin, AgreesWithTheEigenvaluesOfTheFullClosedLoop) {
  std::mt19937_64 rng(3003);
  int checked = 0;
  int stable = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const Eigen::Index n = 3;
    Eigen::VectorXcd sigma(n);
    for (Eigen::Index i = 0; i < n; ++i) sigma(i) = random_sigma(rng);
    if (trial % 3 != 0)  // mostly Re σ > 0 so that γ matters
      for (Eigen::Index i = 0; i < n; ++i)
        sigma(i) = cplx(std::abs(sigma(i).real()) + 0.05, sigma(i).imag());
    double g0 = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) g0 = std::max(g0, gamma_min_formula(sigma(i)));
    double gamma = uniform(rng, 0.05, 4.0);
    if (std::isfinite(g0) && g0 > 0.0 && trial % 2 == 0)
      gamma = g0 * (1.0 + (trial % 4 == 0 ? 1.0 : -1.0) * std::pow(10.0, uniform(rng, -3.0, -0.5)));

    // Roots of every mode by the quadratic formula: the expected spectrum.
    Eigen::VectorXcd expected(2 * n);
    bool truth = true;
    bool near = false;
    for (Eigen::Index i = 0; i < n; ++i) {
      const roots2 r = mode_roots(sigma(i), gamma);
      expected(2 * i) = r.r1;
      expected(2 * i + 1) = r.r2;
      truth = truth && r.hurwitz();
      near = near || r.near_boundary(1e-6);
    }
    if (near) continue;
    ++checked;
    stable += truth ? 1 : 0;

    const prescribed_system sys = with_spectrum(rng, sigma);
    const Eigen::VectorXcd d2 = gamma * sys.d1;
    const Eigen::MatrixXcd loop = double_integrator_closed_loop(sys.a, sys.d1, d2);
    ASSERT_MATRIX_NEAR(loop, closed_loop_by_hand(sys.a, sys.d1, d2), 1e-14);
    const Eigen::VectorXcd eig = reference_eigenvalues(loop);
    const double scale = std::max(1.0, expected.cwiseAbs().maxCoeff());
    EXPECT_SPECTRA_NEAR(eig, expected, 1e-6 * scale) << "gamma = " << gamma;
    const bool eig_stable = eig.real().maxCoeff() < 0.0;
    EXPECT_EQ(eig_stable, truth) << "gamma = " << gamma;
    EXPECT_EQ(gamma > gamma_min(sigma), eig_stable) << "gamma = " << gamma;
  }
  EXPECT_GT(checked, 300);
  EXPECT_GT(stable, 50);
  EXPECT_GT(checked - stable, 50);
}

TEST(DoubleIntegratorClosedLoop, HasTheBlockStructure) {
  std::mt19937_64 rng(4004);
  const Eigen::MatrixXcd a = random_cmatrix(rng, 4, 4);
  const Eigen::VectorXcd d1 = random_cvector(rng, 4);
  const Eigen::VectorXcd d2 = random_cvector(rng, 4);
  const Eigen::MatrixXcd m = double_integrator_closed_loop(a, d1, d2);
  ASSERT_EQ(m.rows(), 8);
  ASSERT_EQ(m.cols(), 8);
  EXPECT_MATRIX_NEAR(m.topLeftCorner(4, 4), Eigen::MatrixXcd::Zero(4, 4), 0.0);
  EXPECT_MATRIX_NEAR(m.topRightCorner(4, 4), Eigen::MatrixXcd::Identity(4, 4), 0.0);
  EXPECT_MATRIX_NEAR(m.bottomLeftCorner(4, 4), (-(a * d1.asDiagonal())).eval(), 1e-15);
  EXPECT_MATRIX_NEAR(m.bottomRightCorner(4, 4), (-(a * d2.asDiagonal())).eval(), 1e-15);
}

// ------------------------------------------------- the paper's (ineqprf)

TEST(PaperInequality, DisagreesWithTheTrueStabilityCondition) {
  // Hand-checked counterexamples in both directions (truth by the roots):
  // σ = 2 + i, γ = 1: γ_min = 1/(√5·√2) ≈ 0.316 < 1, stable; the paper's
  // left side is 8/(1·(1−2)) = −8, not > 1, so it says "no".
  {
    const cplx sigma(2.0, 1.0);
    EXPECT_TRUE(mode_roots(sigma, 1.0).hurwitz());
    EXPECT_FALSE(paper_ineqprf(sigma, 1.0));
  }
  // σ = 0.9 + i, γ = 0.6: the paper's side 0.729/(1·0.1) = 7.29 > 1/0.36,
  // so it says "yes"; but γ_min = 1/(√1.81·√0.9) ≈ 0.784 > 0.6: unstable.
  {
    const cplx sigma(0.9, 1.0);
    EXPECT_FALSE(mode_roots(sigma, 0.6).hurwitz());
    EXPECT_TRUE(paper_ineqprf(sigma, 0.6));
  }
  // And over a random sample.
  std::mt19937_64 rng(5005);
  int checked = 0;
  int disagreements = 0;
  bool reported = false;
  for (int trial = 0; trial < 20000; ++trial) {
    const cplx sigma(uniform(rng, 0.01, 3.0), uniform(rng, -3.0, 3.0));
    const double gamma = uniform(rng, 0.05, 5.0);
    if (sigma.imag() == 0.0 || sigma.real() == 1.0) continue;  // (ineqprf) divides by these
    const roots2 r = mode_roots(sigma, gamma);
    if (r.near_boundary(1e-9)) continue;
    ++checked;
    if (paper_ineqprf(sigma, gamma) != r.hurwitz()) {
      ++disagreements;
      if (!reported) {
        reported = true;
        std::ostringstream out;
        out << "first counterexample: sigma = " << sigma << ", gamma = " << gamma << ", true roots "
            << r.r1 << ", " << r.r2 << " (stable: " << r.hurwitz() << "), (ineqprf) says "
            << paper_ineqprf(sigma, gamma);
        RecordProperty("ineqprf_counterexample", out.str());
        // The library's rule agrees with the truth where the paper does not.
        Eigen::VectorXcd one(1);
        one << sigma;
        EXPECT_EQ(gamma > gamma_min(one), r.hurwitz()) << out.str();
      }
    }
  }
  EXPECT_GT(checked, 19000);
  EXPECT_GT(disagreements, 0);
  EXPECT_TRUE(reported);
}

// ---------------------------------------------------------- verify_double

TEST(VerifyDouble, ReportsGammaAndAgreesWithTheGammaMinRule) {
  std::mt19937_64 rng(6006);
  int checked = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Index n = 4;
    Eigen::VectorXcd sigma(n);
    for (Eigen::Index i = 0; i < n; ++i)
      sigma(i) = cplx(uniform(rng, 0.1, 3.0), uniform(rng, -3.0, 3.0));
    if (trial % 5 == 0) sigma(1) = cplx(-0.3, 1.0);  // unstable whatever γ
    double g0 = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) g0 = std::max(g0, gamma_min_formula(sigma(i)));
    const double gamma = std::isfinite(g0) && trial % 2 == 0 ? g0 * (trial % 4 == 0 ? 1.3 : 0.7)
                                                             : uniform(rng, 0.1, 4.0);
    double max_re = -std::numeric_limits<double>::infinity();
    bool near = false;
    for (Eigen::Index i = 0; i < n; ++i) {
      const roots2 r = mode_roots(sigma(i), gamma);
      max_re = std::max(max_re, r.max_real());
      near = near || r.near_boundary(1e-6);
    }
    if (near) continue;
    ++checked;

    const prescribed_system sys = with_spectrum(rng, sigma);
    const double_verification v = verify_double(sys.a, sys.d1, gamma * sys.d1);
    EXPECT_SPECTRA_NEAR(v.eigenvalues, sigma, 1e-9);
    EXPECT_NEAR(v.min_real_part, sigma.real().minCoeff(), 1e-9);
    ASSERT_TRUE(v.gamma.has_value());
    EXPECT_NEAR(*v.gamma, gamma, 1e-12 * gamma);
    ASSERT_TRUE(v.gamma_min.has_value());
    if (std::isfinite(g0)) {
      EXPECT_NEAR(*v.gamma_min, g0, 1e-7 * std::max(1.0, g0));
    } else {
      EXPECT_TRUE(std::isinf(*v.gamma_min)) << *v.gamma_min;
    }
    EXPECT_EQ(v.stable, gamma > g0) << "gamma = " << gamma << ", gamma_min = " << g0;
    EXPECT_EQ(v.stable, max_re < 0.0);
    // decay rate = −max Re of the closed-loop eigenvalues, from an independent
    // eigen-decomposition of the loop assembled here (and from the roots).
    const Eigen::VectorXcd eig =
        reference_eigenvalues(closed_loop_by_hand(sys.a, sys.d1, gamma * sys.d1));
    EXPECT_NEAR(v.decay_rate, -eig.real().maxCoeff(), 1e-7);
    EXPECT_NEAR(v.decay_rate, -max_re, 1e-6);
    EXPECT_SPECTRA_NEAR(v.closed_loop_eigenvalues, eig, 1e-6);
  }
  EXPECT_GT(checked, 150);
}

TEST(VerifyDouble, NoGammaWhenD2IsNotARealMultipleOfD1) {
  std::mt19937_64 rng(7007);
  Eigen::VectorXcd sigma(3);
  sigma << cplx(1.0, 0.5), cplx(2.0, -1.0), cplx(0.5, 0.2);
  const prescribed_system sys = with_spectrum(rng, sigma);
  Eigen::VectorXcd d2 = 2.0 * sys.d1;
  d2(1) *= 3.0;
  EXPECT_FALSE(verify_double(sys.a, sys.d1, d2).gamma.has_value());
  EXPECT_FALSE(verify_double(sys.a, sys.d1, cplx(1.0, 1.0) * sys.d1).gamma.has_value());
  // The closed loop is still computed and verified from scratch.
  const double_verification v = verify_double(sys.a, sys.d1, d2);
  const Eigen::VectorXcd eig = reference_eigenvalues(closed_loop_by_hand(sys.a, sys.d1, d2));
  EXPECT_SPECTRA_NEAR(v.closed_loop_eigenvalues, eig, 1e-8);
  EXPECT_EQ(v.stable, eig.real().maxCoeff() < 0.0);
  EXPECT_NEAR(v.decay_rate, -eig.real().maxCoeff(), 1e-8);
}

// -------------------------------------------------------- default γ

TEST(DefaultGamma, IsTwiceTheLargerOfGammaMinAndCriticalDamping) {
  std::mt19937_64 rng(8008);
  for (int trial = 0; trial < 1000; ++trial) {
    Eigen::VectorXcd sigma(5);
    for (Eigen::Index i = 0; i < 5; ++i)
      sigma(i) = cplx(uniform(rng, 0.01, 3.0), uniform(rng, -3.0, 3.0));
    double g0 = 0.0;
    double min_abs = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < 5; ++i) {
      g0 = std::max(g0, gamma_min_formula(sigma(i)));
      min_abs = std::min(min_abs, std::abs(sigma(i)));
    }
    const double expected = 2.0 * std::max(g0, 1.0 / std::sqrt(min_abs));
    const double g = default_gamma(sigma);
    ASSERT_GT(g, gamma_min(sigma));
    ASSERT_NEAR(g, expected, 1e-12 * expected);
    // …and it stabilizes every mode.
    for (Eigen::Index i = 0; i < 5; ++i) ASSERT_TRUE(mode_roots(sigma(i), g).hurwitz());
  }
}

// -------------------------------------------------------- stabilize_double

void expect_independently_stable(const Eigen::MatrixXcd& inverse, const double_stabilizer& s) {
  EXPECT_GT(s.gamma, s.gamma_min);
  EXPECT_TRUE(s.verified.stable);
  EXPECT_MATRIX_NEAR(s.d2, (s.gamma * s.d1.d).eval(), 1e-12 * std::max(1.0, s.gamma));
  // With a pairing σ the gains are Φ⁻¹D_iP, similar (by P) to (PΦ⁻¹)D_i:
  // row k of A = PΦ⁻¹ is row σ(k) of Φ⁻¹.
  Eigen::MatrixXcd a = inverse;
  for (std::size_t k = 0; k < s.d1.pairing.size(); ++k) {
    a.row(static_cast<Eigen::Index>(k)) = inverse.row(s.d1.pairing[k]);
  }
  // From scratch: σ = eig(D₁A), γ_min by the formula, the loop assembled here.
  const Eigen::VectorXcd sigma = reference_eigenvalues(s.d1.d.asDiagonal() * a);
  double g0 = 0.0;
  for (Eigen::Index i = 0; i < sigma.size(); ++i) g0 = std::max(g0, gamma_min_formula(sigma(i)));
  EXPECT_NEAR(s.gamma_min, g0, 1e-6 * std::max(1.0, g0));
  EXPECT_GT(s.gamma, g0);
  const Eigen::VectorXcd eig = reference_eigenvalues(closed_loop_by_hand(a, s.d1.d, s.d2));
  EXPECT_LT(eig.real().maxCoeff(), 0.0);
  EXPECT_NEAR(s.verified.decay_rate, -eig.real().maxCoeff(), 1e-8);
}

TEST(StabilizeDouble, FindsAStableDoubleIntegratorForJacobiSix) {
  const transform t = transform::jacobi(6);
  const stabilization<double_stabilizer> result = stabilize_double(t);
  const auto* found = std::get_if<double_stabilizer>(&result);
  ASSERT_NE(found, nullptr) << std::get<no_stabilizer>(result).reason;
  expect_independently_stable(t.inverse(), *found);
  // Default γ is the documented default for the σ found.
  EXPECT_NEAR(found->gamma, default_gamma(found->verified.eigenvalues), 1e-9 * found->gamma);
}

TEST(StabilizeDouble, AcceptsACallersGammaAboveGammaMin) {
  const transform t = transform::jacobi(6);
  const auto first = stabilize_double(t);
  const auto* base = std::get_if<double_stabilizer>(&first);
  ASSERT_NE(base, nullptr);
  double_options options;
  options.gamma = 1.5 * base->gamma_min + 0.5;
  const auto second = stabilize_double(t, options);
  const auto* found = std::get_if<double_stabilizer>(&second);
  ASSERT_NE(found, nullptr) << std::get<no_stabilizer>(second).reason;
  EXPECT_EQ(found->gamma, *options.gamma);
  expect_independently_stable(t.inverse(), *found);
}

TEST(StabilizeDouble, RefusesAGammaBelowGammaMinAtAFixedRate) {
  // Complex weights make Φ complex, so D₁ and its σ are complex and γ_min > 0.
  Eigen::VectorXcd w(6);
  w << cplx(1.0, 1.0), cplx(0.5, -1.0), cplx(2.0, 0.3), cplx(-1.0, 0.7), cplx(0.2, 1.5),
      cplx(1.0, -0.4);
  const transform t = transform::jacobi(6).with_weights(w);
  double_options at_rate;
  at_rate.single.rate = 1.0;
  const auto first = stabilize_double(t, at_rate);
  const auto* base = std::get_if<double_stabilizer>(&first);
  ASSERT_NE(base, nullptr) << std::get<no_stabilizer>(first).reason;
  expect_independently_stable(t.inverse(), *base);
  ASSERT_GT(base->gamma_min, 0.0) << "test premise: σ not all real";

  for (const double factor : {0.5, 1.0}) {  // below, and exactly at, γ_min
    double_options options = at_rate;       // the scale of D₁ is fixed: γ is refused
    options.gamma = factor * base->gamma_min;
    const auto refused = stabilize_double(t, options);
    const auto* none = std::get_if<no_stabilizer>(&refused);
    ASSERT_NE(none, nullptr) << "gamma = " << *options.gamma;
    EXPECT_EQ(none->kind, failure_kind::gamma_too_small);
    EXPECT_TRUE(contains_any(none->reason, {"gamma_min", "γ_min"})) << none->reason;
  }
}

// Without a rate, a γ at or below γ_min scales D₁ up instead: γ_min(cσ) =
// γ_min(σ)/√c, so c = (2γ_min/γ)² leaves the caller's γ at twice the bound.
// Checked against the unscaled search and an independent 2n×2n spectrum.
TEST(StabilizeDouble, AGammaBelowTheBoundScalesD1WhenNoRateIsFixed) {
  Eigen::VectorXcd w(6);
  w << cplx(1.0, 1.0), cplx(0.5, -1.0), cplx(2.0, 0.3), cplx(-1.0, 0.7), cplx(0.2, 1.5),
      cplx(1.0, -0.4);
  const transform t = transform::jacobi(6).with_weights(w);
  const auto first = stabilize_double(t);
  const auto* base = std::get_if<double_stabilizer>(&first);
  ASSERT_NE(base, nullptr) << std::get<no_stabilizer>(first).reason;
  for (const double factor : {0.5, 1.0}) {
    double_options options;
    options.gamma = factor * base->gamma_min;
    const auto result = stabilize_double(t, options);
    const auto* scaled = std::get_if<double_stabilizer>(&result);
    ASSERT_NE(scaled, nullptr) << std::get<no_stabilizer>(result).reason;
    const double c = 4.0 / (factor * factor);
    EXPECT_MATRIX_NEAR(scaled->d1.d, c * base->d1.d, 1e-9 * c * base->d1.d.cwiseAbs().maxCoeff());
    EXPECT_DOUBLE_EQ(scaled->gamma, *options.gamma);
    EXPECT_NEAR(scaled->gamma_min, 0.5 * *options.gamma, 1e-9 * *options.gamma);
    expect_independently_stable(t.inverse(), *scaled);
  }
}

// The same with the matched pairing: the scaled D₁ is verified with its σ.
TEST(StabilizeDouble, AGammaBelowTheBoundScalesAPairedD1) {
  const transform t = transform::jacobi(6);
  double_options options;
  options.single.pairing = pairing_choice::matched;
  const auto first = stabilize_double(t, options);
  const auto* base = std::get_if<double_stabilizer>(&first);
  ASSERT_NE(base, nullptr) << std::get<no_stabilizer>(first).reason;
  ASSERT_GT(base->gamma_min, 0.0);
  options.gamma = 0.5 * base->gamma_min;
  const auto result = stabilize_double(t, options);
  const auto* scaled = std::get_if<double_stabilizer>(&result);
  ASSERT_NE(scaled, nullptr) << std::get<no_stabilizer>(result).reason;
  EXPECT_EQ(scaled->d1.pairing, base->d1.pairing);
  EXPECT_NEAR(scaled->gamma_min, 0.5 * *options.gamma, 1e-9 * *options.gamma);
  expect_independently_stable(t.inverse(), *scaled);
}

// Φ = W·T with a real chain T and complex weights: D₁ is the real D of T
// re-weighted (the single integrator's rule), D₂ = γD₁, and the loop is
// checked on Φ by the test's own eigen-solver.
TEST(StabilizeDouble, AWeightedTransformUsesTheRealStabilizerOfItsBase) {
  std::mt19937_64 rng(47);
  for (const int n : {4, 8, 12}) {
    SCOPED_TRACE("n = " + std::to_string(n));
    const transform base = transform::jacobi(n);
    const cvector w = random_cvector(rng, n);
    const transform weighted = base.with_weights(w);
    const auto result = stabilize_double(weighted);
    const auto* found = std::get_if<double_stabilizer>(&result);
    ASSERT_NE(found, nullptr) << std::get<no_stabilizer>(result).reason;
    const cvector d_base = found->d1.d.cwiseQuotient(w);
    EXPECT_LE(d_base.imag().cwiseAbs().maxCoeff(), 1e-12 * d_base.cwiseAbs().maxCoeff());
    EXPECT_MATRIX_NEAR(found->d2, cvector(found->gamma * found->d1.d),
                       1e-12 * found->d2.cwiseAbs().maxCoeff());
    expect_independently_stable(weighted.inverse(), *found);
  }
}

TEST(StabilizeDouble, PropagatesAProvedImpossibility) {
  // [[0,1],[1,0]] has a zero diagonal: trace(D₁A) = 0, no D₁ exists.
  Eigen::MatrixXcd a(2, 2);
  a << 0.0, 1.0, 1.0, 0.0;
  const auto result = stabilize_double(a);
  const auto* none = std::get_if<no_stabilizer>(&result);
  ASSERT_NE(none, nullptr);
  EXPECT_EQ(none->kind, failure_kind::proved_impossible);
  EXPECT_FALSE(none->reason.empty());
}

}  // namespace
