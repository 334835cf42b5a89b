// Transforms ξ = Φ z (docs/mathematics.md §1): Jacobi, the paper's hexagon, dense
// matrices, complex weights, and the preconditions a user is told about.
#include "formation/core/transform.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "formation/core/error.hpp"
#include "support/matrix_near.hpp"
#include "support/test_support.hpp"

namespace {

using namespace formation::core;
using namespace formation::test;

// Φ built directly from the definition of docs/mathematics.md §1:
//   ξ_k = √μ_k (z_{k+1} − Σ_{i≤k} m_i z_i / M_k),  1/μ_k = 1/M_k + 1/m_{k+1},
//   ξ_n = Σ m_i z_i / M_n.
Eigen::MatrixXd jacobi_from_definition(const std::vector<double>& m) {
  const auto n = static_cast<Eigen::Index>(m.size());
  Eigen::MatrixXd phi = Eigen::MatrixXd::Zero(n, n);
  double prefix = 0.0;                    // M_k
  for (Eigen::Index k = 1; k < n; ++k) {  // row k-1 is ξ_k
    prefix += m[static_cast<std::size_t>(k - 1)];
    const double next = m[static_cast<std::size_t>(k)];  // m_{k+1}
    const double sqrt_mu = std::sqrt(1.0 / (1.0 / prefix + 1.0 / next));
    for (Eigen::Index i = 0; i < k; ++i)
      phi(k - 1, i) = -sqrt_mu * m[static_cast<std::size_t>(i)] / prefix;
    phi(k - 1, k) = sqrt_mu;
  }
  const double total = prefix + m.back();
  for (Eigen::Index i = 0; i < n; ++i) phi(n - 1, i) = m[static_cast<std::size_t>(i)] / total;
  return phi;
}

std::vector<double> random_masses(std::mt19937_64& rng, int n) {
  std::vector<double> m(static_cast<std::size_t>(n));
  for (double& x : m) x = uniform(rng, 0.1, 10.0);
  return m;
}

// The paper's eq (phi), written out by hand from the paper.
Eigen::MatrixXd paper_phi() {
  const double s = 1.0 / std::sqrt(2.0);
  Eigen::MatrixXd phi(6, 6);
  phi << -s, s, 0, 0, 0, 0,                //
      0, 0, s, -s, 0, 0,                   //
      0, 0, 0, 0, s, -s,                   //
      -0.5, -0.5, 0.5, 0.5, 0, 0,          //
      0.25, 0.25, 0.25, 0.25, -0.5, -0.5,  //
      1.0 / 6, 1.0 / 6, 1.0 / 6, 1.0 / 6, 1.0 / 6, 1.0 / 6;
  return phi;
}

// ---------------------------------------------------------------- Jacobi

TEST(JacobiTransform, MatchesTheDefinitionForRandomMasses) {
  std::mt19937_64 rng(20240601);
  for (int n : {2, 3, 4, 6, 9, 17}) {
    for (int trial = 0; trial < 5; ++trial) {
      const std::vector<double> m = random_masses(rng, n);
      const transform t = transform::jacobi(n, m);
      EXPECT_EQ(t.size(), n);
      EXPECT_EQ(t.kind(), transform_kind::jacobi);
      EXPECT_TRUE(t.is_real());
      EXPECT_MATRIX_NEAR(t.matrix(), jacobi_from_definition(m), 1e-13) << "n = " << n;
    }
  }
}

TEST(JacobiTransform, DefaultMassesAreUnitMasses) {
  for (int n : {2, 5, 8}) {
    const std::vector<double> ones(static_cast<std::size_t>(n), 1.0);
    EXPECT_MATRIX_NEAR(transform::jacobi(n).matrix(), jacobi_from_definition(ones), 1e-14);
    EXPECT_MATRIX_NEAR(transform::jacobi(n).matrix(), transform::jacobi(n, ones).matrix(), 0.0);
  }
}

TEST(JacobiTransform, UnitMassesGiveOrthonormalShapeRowsAndTheMean) {
  // With unit masses √μ_k = √(k/(k+1)), so row k has squared norm
  // (k/(k+1))·(1 + k·(1/k)²) = 1; shape rows sum to zero so they are
  // orthogonal to the mean row (1/n,…,1/n), whose squared norm is 1/n.
  // Hence Φ Φᵀ = diag(1,…,1,1/n).
  for (int n : {2, 3, 6, 10, 25}) {
    const transform t = transform::jacobi(n);
    Eigen::VectorXd expected_diag = Eigen::VectorXd::Ones(n);
    expected_diag(n - 1) = 1.0 / n;
    const Eigen::MatrixXd expected = expected_diag.asDiagonal();
    EXPECT_MATRIX_NEAR(t.matrix() * t.matrix().transpose(), expected, 1e-13) << "n = " << n;
    // The explicit √(k/(k+1)) of the paper's eq (jack7).
    for (Eigen::Index k = 1; k < n; ++k) {
      const double kd = static_cast<double>(k);
      EXPECT_NEAR(t.matrix()(k - 1, k).real(), std::sqrt(kd / (kd + 1.0)), 1e-14);
      EXPECT_NEAR(t.matrix()(k - 1, 0).real(), -std::sqrt(kd / (kd + 1.0)) / kd, 1e-14);
    }
  }
}

TEST(JacobiTransform, InverseIsTheInverse) {
  std::mt19937_64 rng(7);
  for (int n : {2, 5, 12, 40}) {
    const transform t = transform::jacobi(n, random_masses(rng, n));
    const Eigen::MatrixXcd identity = Eigen::MatrixXcd::Identity(n, n);
    EXPECT_MATRIX_NEAR(t.inverse() * t.matrix(), identity, 1e-12);
    EXPECT_MATRIX_NEAR(t.matrix() * t.inverse(), identity, 1e-12);
  }
}

TEST(JacobiTransform, StructuredApplyAgreesWithTheDenseMatrices) {
  std::mt19937_64 rng(11);
  for (int n : {2, 3, 7, 30, 100}) {
    const transform t = transform::jacobi(n, random_masses(rng, n));
    for (int trial = 0; trial < 3; ++trial) {
      const Eigen::VectorXcd z = random_cvector(rng, n);
      const Eigen::VectorXcd xi = random_cvector(rng, n);
      EXPECT_MATRIX_NEAR(t.apply(z), (t.matrix() * z).eval(), 1e-12) << "n = " << n;
      EXPECT_MATRIX_NEAR(t.apply_inverse(xi), (t.inverse() * xi).eval(), 1e-11) << "n = " << n;
      EXPECT_MATRIX_NEAR(t.apply_inverse(t.apply(z)), z, 1e-12) << "n = " << n;
      EXPECT_MATRIX_NEAR(t.apply(t.apply_inverse(xi)), xi, 1e-12) << "n = " << n;
    }
  }
}

TEST(JacobiTransform, LastComponentIsTheWeightedMean) {
  std::mt19937_64 rng(3);
  const std::vector<double> m = random_masses(rng, 5);
  const Eigen::VectorXcd z = random_cvector(rng, 5);
  cplx weighted_sum{0.0, 0.0};
  double total = 0.0;
  for (Eigen::Index i = 0; i < 5; ++i) {
    weighted_sum += m[static_cast<std::size_t>(i)] * z(i);
    total += m[static_cast<std::size_t>(i)];
  }
  const Eigen::VectorXcd xi = transform::jacobi(5, m).apply(z);
  EXPECT_NEAR(std::abs(xi(4) - weighted_sum / total), 0.0, 1e-14);
}

// ---------------------------------------------------------------- dense

// Chain order (docs/mathematics.md §1 over the agents o(0), o(1), …): written out with
// the chain's own indices, ξ_k = √μ_k (z_{o(k+1)} − Σ_{i≤k} m_{o(i)} z_{o(i)} / M_k).
Eigen::MatrixXd jacobi_in_order_from_definition(const std::vector<double>& m,
                                                const std::vector<int>& o) {
  const auto n = static_cast<Eigen::Index>(m.size());
  Eigen::MatrixXd phi = Eigen::MatrixXd::Zero(n, n);
  auto mass = [&](Eigen::Index k) {
    return m[static_cast<std::size_t>(o[static_cast<std::size_t>(k)])];
  };
  auto col = [&](Eigen::Index k) {
    return static_cast<Eigen::Index>(o[static_cast<std::size_t>(k)]);
  };
  double prefix = 0.0;
  for (Eigen::Index k = 1; k < n; ++k) {
    prefix += mass(k - 1);
    const double sqrt_mu = std::sqrt(1.0 / (1.0 / prefix + 1.0 / mass(k)));
    for (Eigen::Index i = 0; i < k; ++i) phi(k - 1, col(i)) = -sqrt_mu * mass(i) / prefix;
    phi(k - 1, col(k)) = sqrt_mu;
  }
  const double total = prefix + mass(n - 1);
  for (Eigen::Index i = 0; i < n; ++i) phi(n - 1, col(i)) = mass(i) / total;
  return phi;
}

TEST(JacobiTransform, PropertyChainOrderMatchesTheDefinitionAndTheStructuredApply) {
  std::mt19937_64 rng(41);
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 2 + trial % 12;
    const std::vector<double> m = random_masses(rng, n);
    std::vector<int> order(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) order[static_cast<std::size_t>(k)] = k;
    std::shuffle(order.begin(), order.end(), rng);
    const transform t = transform::jacobi(n, m, order);
    EXPECT_MATRIX_NEAR(t.matrix(), jacobi_in_order_from_definition(m, order).cast<complex>(),
                       1e-12);
    EXPECT_EQ(t.order(), order);
    const cvector z = random_cvector(rng, n);
    EXPECT_MATRIX_NEAR(t.apply(z), cvector(t.matrix() * z), 1e-12);
    EXPECT_MATRIX_NEAR(t.apply_inverse(z), cvector(t.inverse() * z), 1e-9);
  }
}

// Starting the chain with the last agent pairs ξ_k with the agent it
// introduces: every row of Φ⁻¹ but the last is upper triangular.
TEST(JacobiTransform, LastAgentFirstMakesTheInverseTriangularButItsLastRow) {
  for (const int n : {2, 3, 6, 20, 50}) {
    const transform t = transform::jacobi(n, {}, transform::last_agent_first(n));
    const Eigen::MatrixXd a = t.inverse().real();
    for (Eigen::Index i = 1; i + 1 < n; ++i) {
      EXPECT_LT(a.row(i).head(i).cwiseAbs().maxCoeff(), 1e-12) << "n = " << n << ", row " << i;
    }
    // diagonal √μ_k = √(k/(k+1)) > 0 along the chain (unit masses)
    for (Eigen::Index k = 0; k + 1 < n; ++k) {
      EXPECT_NEAR(a(k, k), std::sqrt(static_cast<double>(k + 1) / static_cast<double>(k + 2)),
                  1e-12)
          << "n = " << n;
    }
  }
}

TEST(TransformPreconditions, BadChainOrdersAreRefused) {
  EXPECT_EQ(catch_precondition([] { (void)transform::jacobi(3, {}, {0, 1}); }).field, "order");
  EXPECT_EQ(catch_precondition([] { (void)transform::jacobi(3, {}, {0, 1, 1}); }).field, "order/2");
  EXPECT_EQ(catch_precondition([] { (void)transform::jacobi(3, {}, {0, 3, 1}); }).field, "order/1");
  EXPECT_EQ(catch_precondition([] {
              (void)transform::jacobi(3, {}, {-1, 0, 1});
            }).field,
            "order/0");
}

TEST(DenseTransform, ApplyAgreesWithTheMatricesForRandomComplexMatrices) {
  std::mt19937_64 rng(99);
  for (int n : {2, 4, 9}) {
    // A random complex matrix plus a multiple of the identity: well conditioned.
    const Eigen::MatrixXcd phi = random_cmatrix(rng, n, n) + 3.0 * Eigen::MatrixXcd::Identity(n, n);
    const transform t = transform::from_matrix(phi);
    EXPECT_EQ(t.kind(), transform_kind::matrix);
    EXPECT_FALSE(t.is_real());
    EXPECT_MATRIX_NEAR(t.matrix(), phi, 0.0);
    EXPECT_MATRIX_NEAR((t.inverse() * phi).eval(), Eigen::MatrixXcd::Identity(n, n), 1e-12);
    const Eigen::VectorXcd z = random_cvector(rng, n);
    const Eigen::VectorXcd xi = random_cvector(rng, n);
    EXPECT_MATRIX_NEAR(t.apply(z), (phi * z).eval(), 1e-13);
    EXPECT_MATRIX_NEAR(t.apply_inverse(xi), (t.inverse() * xi).eval(), 1e-13);
    EXPECT_MATRIX_NEAR(t.apply_inverse(t.apply(z)), z, 1e-12);
  }
}

TEST(DenseTransform, RealMatrixIsReal) {
  const transform t = transform::from_matrix(paper_phi().cast<cplx>());
  EXPECT_TRUE(t.is_real());
}

// ---------------------------------------------------------------- weights

TEST(WeightedTransform, MatrixIsDiagonalWeightsTimesPhi) {
  std::mt19937_64 rng(5);
  for (int n : {2, 6, 11}) {
    const transform base = transform::jacobi(n, random_masses(rng, n));
    Eigen::VectorXcd w(n);
    for (Eigen::Index i = 0; i < n; ++i)
      w(i) = std::polar(uniform(rng, 0.5, 2.0), uniform(rng, -3.0, 3.0));
    const transform t = base.with_weights(w);
    const Eigen::MatrixXcd expected = w.asDiagonal() * base.matrix();
    EXPECT_MATRIX_NEAR(t.matrix(), expected, 1e-14);
    EXPECT_MATRIX_NEAR((t.inverse() * expected).eval(), Eigen::MatrixXcd::Identity(n, n), 1e-12);
    EXPECT_FALSE(t.is_real());
    ASSERT_TRUE(t.weights().has_value());
    EXPECT_MATRIX_NEAR(*t.weights(), w, 0.0);
    EXPECT_FALSE(base.weights().has_value());
    // apply goes through the weights: ξ = W Φ z, z = Φ⁻¹ W⁻¹ ξ.
    const Eigen::VectorXcd z = random_cvector(rng, n);
    EXPECT_MATRIX_NEAR(t.apply(z), (expected * z).eval(), 1e-12);
    const Eigen::VectorXcd xi = random_cvector(rng, n);
    const Eigen::VectorXcd unweighted = xi.cwiseQuotient(w);
    EXPECT_MATRIX_NEAR(t.apply_inverse(xi), (base.inverse() * unweighted).eval(), 1e-11);
    EXPECT_MATRIX_NEAR(t.apply_inverse(t.apply(z)), z, 1e-12);
  }
}

TEST(WeightedTransform, DenseTransformWithWeights) {
  std::mt19937_64 rng(6);
  const Eigen::MatrixXcd phi = paper_phi().cast<cplx>();
  const Eigen::VectorXcd w = random_cvector(rng, 6) + Eigen::VectorXcd::Constant(6, cplx(2.0, 0.0));
  const transform t = transform::paper_hexagon().with_weights(w);
  const Eigen::MatrixXcd expected = w.asDiagonal() * phi;
  EXPECT_MATRIX_NEAR(t.matrix(), expected, 1e-14);
  const Eigen::VectorXcd z = random_cvector(rng, 6);
  EXPECT_MATRIX_NEAR(t.apply(z), (expected * z).eval(), 1e-13);
  EXPECT_MATRIX_NEAR(t.apply_inverse(t.apply(z)), z, 1e-12);
}

TEST(WeightedTransform, RealWeightsKeepARealTransformReal) {
  Eigen::VectorXcd w(3);
  w << 1.0, -2.0, 0.5;
  const transform t = transform::jacobi(3).with_weights(w);
  EXPECT_TRUE(t.is_real());
  Eigen::VectorXcd cw = w;
  cw(1) = cplx(-2.0, 1e-3);
  EXPECT_FALSE(transform::jacobi(3).with_weights(cw).is_real());
}

// ---------------------------------------------------------------- hexagon

TEST(PaperHexagon, IsTheMatrixOfThePaperEquationPhi) {
  const transform t = transform::paper_hexagon();
  EXPECT_EQ(t.size(), 6);
  EXPECT_EQ(t.kind(), transform_kind::paper_hexagon);
  EXPECT_TRUE(t.is_real());
  EXPECT_MATRIX_NEAR(t.matrix(), paper_phi(), 1e-15);
}

TEST(PaperHexagon, ShapeRowsAnnihilateTranslations) {
  const transform t = transform::paper_hexagon();
  const Eigen::MatrixXcd& phi = t.matrix();
  const Eigen::VectorXcd row_sums = phi * Eigen::VectorXcd::Ones(6);
  Eigen::VectorXcd expected = Eigen::VectorXcd::Zero(6);
  expected(5) = 1.0;  // the mean of a constant is that constant
  EXPECT_MATRIX_NEAR(row_sums, expected, 1e-15);
}

TEST(PaperHexagon, InverseIsPhiTransposeTimesInverseRowNorms) {
  // The rows of eq (phi) are mutually orthogonal with squared norms
  // 1,1,1,1,3/4,1/6 (by hand), so Φ⁻¹ = Φᵀ diag(1,1,1,1,4/3,6).
  Eigen::VectorXd inv_norms(6);
  inv_norms << 1, 1, 1, 1, 4.0 / 3.0, 6;
  const Eigen::MatrixXd expected = paper_phi().transpose() * inv_norms.asDiagonal();
  EXPECT_MATRIX_NEAR(transform::paper_hexagon().inverse(), expected, 1e-14);
}

TEST(PaperHexagon, IsNotTheJacobiTransform) {
  const transform hex = transform::paper_hexagon();
  const transform jac = transform::jacobi(6);
  const double diff = (hex.matrix() - jac.matrix()).cwiseAbs().maxCoeff();
  EXPECT_GT(diff, 0.1);
  EXPECT_NE(hex.kind(), transform_kind::jacobi);
  EXPECT_TRUE(hex.masses().empty());
}

// ---------------------------------------------------------------- bad input

void expect_precondition(const std::function<void()>& f, const std::string& field,
                         std::initializer_list<const char*> any_of_words,
                         bool field_prefix_ok = false) {
  const caught_precondition c = catch_precondition(f);
  ASSERT_TRUE(c.thrown) << "expected precondition_error on field " << field;
  if (field_prefix_ok) {
    EXPECT_TRUE(c.field == field || c.field.rfind(field + "/", 0) == 0)
        << "field() = '" << c.field << "', expected '" << field << "' or below it";
  } else {
    EXPECT_EQ(c.field, field) << "message: " << c.message;
  }
  EXPECT_TRUE(contains_any(c.message, any_of_words)) << "what() = '" << c.message << "'";
}

TEST(TransformPreconditions, NonSquareMatrixIsRefused) {
  expect_precondition([] { (void)transform::from_matrix(Eigen::MatrixXcd::Ones(2, 3)); }, "matrix",
                      {"square"});
  expect_precondition([] { (void)transform::from_matrix(Eigen::MatrixXcd::Ones(4, 1)); }, "matrix",
                      {"square"});
}

TEST(TransformPreconditions, FewerThanTwoAgentsIsRefused) {
  expect_precondition([] { (void)transform::from_matrix(Eigen::MatrixXcd::Ones(1, 1)); }, "matrix",
                      {"2"});
  expect_precondition([] { (void)transform::from_matrix(Eigen::MatrixXcd(0, 0)); }, "matrix",
                      {"2", "square", "empty"});
  for (int n : {1, 0, -3}) {
    const caught_precondition c = catch_precondition([n] { (void)transform::jacobi(n); });
    ASSERT_TRUE(c.thrown) << "jacobi(" << n << ")";
    EXPECT_EQ(c.field, "n") << c.message;
    EXPECT_TRUE(contains_any(c.message, {"2"})) << c.message;
  }
}

TEST(TransformPreconditions, NonFiniteEntriesAreRefused) {
  for (double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
        -std::numeric_limits<double>::infinity()}) {
    Eigen::MatrixXcd m = Eigen::MatrixXcd::Identity(3, 3);
    m(1, 2) = bad;
    expect_precondition([&m] { (void)transform::from_matrix(m); }, "matrix", {"finite"},
                        /*field_prefix_ok=*/true);
    m(1, 2) = cplx(0.0, bad);  // a non-finite imaginary part counts too
    expect_precondition([&m] { (void)transform::from_matrix(m); }, "matrix", {"finite"},
                        /*field_prefix_ok=*/true);
  }
}

TEST(TransformPreconditions, ExactlySingularMatrixIsRefusedWithItsConditionNumber) {
  Eigen::MatrixXcd m(2, 2);
  m << 1.0, 2.0, 2.0, 4.0;
  expect_precondition([&m] { (void)transform::from_matrix(m); }, "matrix", {"singular"});
  expect_precondition([&m] { (void)transform::from_matrix(m); }, "matrix", {"condition"});
  Eigen::MatrixXcd zero_row = Eigen::MatrixXcd::Identity(3, 3);
  zero_row(2, 2) = 0.0;
  expect_precondition([&zero_row] { (void)transform::from_matrix(zero_row); }, "matrix",
                      {"singular"});
}

TEST(TransformPreconditions, NumericallySingularMatrixIsRefusedWithItsConditionNumber) {
  // cond([[1,1],[1,1+1e-14]]) ≈ 4e14 > max_condition_number = 1e12.
  Eigen::MatrixXcd m(2, 2);
  m << 1.0, 1.0, 1.0, 1.0 + 1e-14;
  const caught_precondition c = catch_precondition([&m] { (void)transform::from_matrix(m); });
  ASSERT_TRUE(c.thrown);
  EXPECT_EQ(c.field, "matrix");
  EXPECT_TRUE(contains_any(c.message, {"condition"})) << c.message;
  EXPECT_TRUE(contains_any(c.message, {"singular", "ill-conditioned", "invertible"})) << c.message;
  // …whereas a merely ill-conditioned one (cond ≈ 4e8) is accepted.
  Eigen::MatrixXcd ok(2, 2);
  ok << 1.0, 1.0, 1.0, 1.0 + 1e-8;
  EXPECT_NO_THROW((void)transform::from_matrix(ok));
  const transform t = transform::from_matrix(ok);
  // cond = σ_max/σ_min; for [[1,1],[1,1+e]] σ_max ≈ 2, σ_min ≈ e/2.
  EXPECT_NEAR(t.condition_number() / 4e8, 1.0, 1e-6);
}

TEST(TransformPreconditions, BadWeightsAreRefused) {
  const transform t = transform::jacobi(4);
  Eigen::VectorXcd w = Eigen::VectorXcd::Ones(4);
  w(2) = 0.0;
  expect_precondition([&] { (void)t.with_weights(w); }, "weights/2",
                      {"zero", "nonzero", "non-zero"});
  w(2) = std::numeric_limits<double>::quiet_NaN();
  expect_precondition([&] { (void)t.with_weights(w); }, "weights/2", {"finite"});
  const Eigen::VectorXcd short_w = Eigen::VectorXcd::Ones(3);
  expect_precondition([&] { (void)t.with_weights(short_w); }, "weights", {"4"});
  const Eigen::VectorXcd long_w = Eigen::VectorXcd::Ones(5);
  expect_precondition([&] { (void)t.with_weights(long_w); }, "weights", {"4"});
}

TEST(TransformPreconditions, BadMassesAreRefused) {
  expect_precondition(
      [] {
        (void)transform::jacobi(4, {1.0, 1.0, 0.0, 1.0});
      },
      "masses/2", {"positive", "> 0", ">0"});
  expect_precondition(
      [] {
        (void)transform::jacobi(4, {-1.0, 1.0, 1.0, 1.0});
      },
      "masses/0", {"positive", "> 0", ">0"});
  expect_precondition([] { (void)transform::jacobi(3, {1.0, 1.0}); }, "masses", {"3"});
  expect_precondition([] { (void)transform::jacobi(3, {1.0, 1.0, 1.0, 1.0}); }, "masses", {"3"});
  expect_precondition(
      [] {
        (void)transform::jacobi(3, {1.0, std::numeric_limits<double>::quiet_NaN(), 1.0});
      },
      "masses/1", {"finite"});
  expect_precondition(
      [] {
        (void)transform::jacobi(3, {1.0, 1.0, std::numeric_limits<double>::infinity()});
      },
      "masses/2", {"finite"});
}

TEST(TransformPreconditions, ApplyRefusesAVectorOfTheWrongSize) {
  for (const transform& t : {transform::jacobi(4), transform::paper_hexagon()}) {
    const Eigen::VectorXcd wrong = Eigen::VectorXcd::Ones(t.size() + 1);
    EXPECT_TRUE(catch_precondition([&] { (void)t.apply(wrong); }).thrown);
    EXPECT_TRUE(catch_precondition([&] { (void)t.apply_inverse(wrong); }).thrown);
  }
}

}  // namespace
