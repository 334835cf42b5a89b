// design_single / design_double: the objective shapes the construction's D,
// every result comes verified and assessed, and the report of a paired loop
// is the report of K = Φ⁻¹DP, all checked against dense computations here.
#include "formation/core/stabilizer_design.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>
#include <variant>
#include <vector>

#include "formation/core/error.hpp"
#include "formation/core/transform.hpp"
#include "support/lyapunov_reference.hpp"
#include "support/test_support.hpp"

namespace {

using namespace formation::core;
using namespace formation::test;

template <class T>
T expect_found(stabilization<T> result) {
  if (const auto* failure = std::get_if<no_stabilizer>(&result)) {
    ADD_FAILURE() << failure->reason;
    return T{};
  }
  return std::get<T>(std::move(result));
}

double min_real_part(const Eigen::MatrixXcd& k) {
  return reference_eigenvalues(k).real().minCoeff();
}

// The report of a paired loop is that of the dense K = A·D·P: its decay rate
// and LQ cost from an eigen-solve and a Kronecker Lyapunov solve of K.
TEST(StabilizerDesign, APairedLoopIsAssessedAsItsDenseGain) {
  std::mt19937_64 rng(2024);
  for (int trial = 0; trial < 6; ++trial) {
    const transform t = transform::jacobi(5 + trial % 3);
    stabilizer_options construction;
    construction.pairing = pairing_choice::matched;
    design_options options;
    options.construction = construction;
    const designed_single s = expect_found(design_single(t, options));
    ASSERT_FALSE(s.stabilizer.d.size() == 0);
    const Eigen::MatrixXcd k = gain_matrix(t.inverse(), s.stabilizer.d, s.stabilizer.pairing);
    EXPECT_NEAR(s.quality.decay_rate, min_real_part(k), 1e-9 * std::abs(min_real_part(k)));
    const double r = 0.5 + uniform(rng, 0.0, 1.0);
    const quality_report q =
        assess_paired_single(t.inverse(), s.stabilizer.d, s.stabilizer.pairing, {r, {}});
    const double reference = kronecker_lq_cost(k, r);
    EXPECT_NEAR(q.lq_cost, reference, 1e-7 * reference) << "trial " << trial;
  }
}

// lq: never worse than the margin construction's best scaling, verified
// stable, and the report's J is the descent's.
TEST(StabilizerDesign, TheLqObjectiveLowersTheCostOfTheMarginResult) {
  for (const transform& t : {transform::jacobi(8), transform::paper_hexagon()}) {
    design_options margin;
    const designed_single base = expect_found(design_single(t, margin));
    design_options lq;
    lq.objective = design_objective::lq;
    const designed_single tuned = expect_found(design_single(t, lq));
    ASSERT_TRUE(tuned.descent.has_value());
    const Eigen::MatrixXcd k0 = gain_matrix(t.inverse(), base.stabilizer.d, {});
    const Eigen::MatrixXcd k = gain_matrix(t.inverse(), tuned.stabilizer.d, {});
    const double best_scaled = kronecker_best_scaled_cost(k0, 1.0);
    const double tuned_cost = kronecker_lq_cost(k, 1.0);
    EXPECT_LT(tuned_cost, best_scaled);
    EXPECT_NEAR(tuned.quality.lq_cost, tuned_cost, 1e-7 * tuned_cost);
    EXPECT_TRUE(tuned.stabilizer.verified.stable);
    EXPECT_GT(min_real_part(k), 0.0);
  }
}

// A rate is a constraint for lq and transient, met by every result.
TEST(StabilizerDesign, ARateIsMetByEveryObjective) {
  const transform t = transform::jacobi(6);
  for (const design_objective objective :
       {design_objective::margin, design_objective::lq, design_objective::transient}) {
    design_options options;
    options.objective = objective;
    options.construction.rate = 2.0;
    options.max_iterations = 30;
    const designed_single s = expect_found(design_single(t, options));
    const double rate = min_real_part(gain_matrix(t.inverse(), s.stabilizer.d, {}));
    EXPECT_GE(rate, 2.0 * (1.0 - 1e-9)) << to_string(objective);
  }
}

TEST(StabilizerDesign, DoubleIntegratorsTakeTheMarginObjectiveOnly) {
  const transform t = transform::jacobi(4);
  design_options options;
  options.objective = design_objective::lq;
  EXPECT_THROW((void)design_double(t, options, std::nullopt), precondition_error);
  options.objective = design_objective::margin;
  const designed_double s = expect_found(design_double(t, options, std::nullopt));
  EXPECT_GT(s.quality.decay_rate, 0.0);
  EXPECT_NEAR(s.quality.decay_rate, s.stabilizer.verified.decay_rate,
              1e-9 * s.stabilizer.verified.decay_rate);
  options.effort_weight = 0.0;
  EXPECT_THROW((void)design_double(t, options, std::nullopt), precondition_error);
}

// Without `assess` the report is left default-constructed (lq_cost 0), for
// single and double integrators alike; with it J is positive.
TEST(StabilizerDesign, TheReportIsComputedOnlyWhenAsked) {
  const transform t = transform::jacobi(4);
  design_options options;
  EXPECT_GT(expect_found(design_single(t, options)).quality.lq_cost, 0.0);
  EXPECT_GT(expect_found(design_double(t, options, std::nullopt)).quality.lq_cost, 0.0);
  options.assess = false;
  EXPECT_EQ(expect_found(design_single(t, options)).quality.lq_cost, 0.0);
  EXPECT_EQ(expect_found(design_double(t, options, std::nullopt)).quality.lq_cost, 0.0);
}

}  // namespace
