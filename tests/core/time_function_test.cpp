// Time functions of docs/mathematics.md §5: values and exact derivatives, checked against
// closed forms written out here and against central finite differences.
#include "formation/core/time_function.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "formation/core/error.hpp"
#include "support/test_support.hpp"

namespace {

using formation::core::time_function;
using formation::core::time_jet;

TEST(TimeFunction, DefaultIsTheConstantZero) {
  const time_jet j = time_function().evaluate(3.0);
  EXPECT_EQ(j.value, 0.0);
  EXPECT_EQ(j.first, 0.0);
  EXPECT_EQ(j.second, 0.0);
}

TEST(TimeFunction, ClosedFormsOfEachKind) {
  const time_jet c = time_function::constant(2.5).evaluate(7.0);
  EXPECT_EQ(c.value, 2.5);
  EXPECT_EQ(c.first, 0.0);
  const time_jet l = time_function::linear(1.0, -0.5).evaluate(4.0);
  EXPECT_DOUBLE_EQ(l.value, -1.0);
  EXPECT_DOUBLE_EQ(l.first, -0.5);
  EXPECT_EQ(l.second, 0.0);
  // 1 + 2 sin(3t + 0.5) at t = 0.2: derivatives 6 cos(1.1) and −18 sin(1.1)
  const time_jet s = time_function::sine(1.0, 2.0, 3.0, 0.5).evaluate(0.2);
  EXPECT_NEAR(s.value, 1.0 + 2.0 * std::sin(1.1), 1e-15);
  EXPECT_NEAR(s.first, 6.0 * std::cos(1.1), 1e-14);
  EXPECT_NEAR(s.second, -18.0 * std::sin(1.1), 1e-14);
}

TEST(TimeFunction, SumAddsValuesAndDerivatives) {
  // t + sin t, the paper's centroid path c(t) = t + i sin t split in parts
  const time_function f =
      time_function::sum({time_function::linear(0.0, 1.0), time_function::sine(0.0, 1.0, 1.0, 0.0),
                          time_function::constant(-2.0)});
  const time_jet j = f.evaluate(0.7);
  EXPECT_NEAR(j.value, 0.7 + std::sin(0.7) - 2.0, 1e-15);
  EXPECT_NEAR(j.first, 1.0 + std::cos(0.7), 1e-15);
  EXPECT_NEAR(j.second, -std::sin(0.7), 1e-15);
}

// Property: exact derivatives agree with central differences, for random
// nested sums (fixed seed).
TEST(TimeFunction, PropertyDerivativesMatchFiniteDifferences) {
  std::mt19937_64 rng(41);
  auto u = [&](double lo, double hi) { return formation::test::uniform(rng, lo, hi); };
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<time_function> terms;
    const int count = 1 + trial % 4;
    for (int k = 0; k < count; ++k) {
      switch ((trial + k) % 3) {
        case 0:
          terms.push_back(time_function::linear(u(-2, 2), u(-2, 2)));
          break;
        case 1:
          terms.push_back(time_function::sine(u(-2, 2), u(-2, 2), u(-3, 3), u(-3, 3)));
          break;
        default:
          terms.push_back(time_function::sum(
              {time_function::constant(u(-1, 1)), time_function::sine(0, u(-1, 1), u(-2, 2), 0)}));
      }
    }
    const time_function f = time_function::sum(std::move(terms));
    const double t = u(-5, 5);
    const double h = 1e-4;
    const time_jet j = f.evaluate(t);
    const double d1 = (f.value(t + h) - f.value(t - h)) / (2 * h);
    const double d2 = (f.value(t + h) - 2 * f.value(t) + f.value(t - h)) / (h * h);
    EXPECT_NEAR(j.first, d1, 1e-6) << "trial " << trial;
    EXPECT_NEAR(j.second, d2, 1e-4) << "trial " << trial;
  }
}

TEST(TimeFunction, NonFiniteParametersArePreconditionErrors) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(formation::test::catch_precondition([&] { (void)time_function::constant(nan); }).field,
            "value");
  EXPECT_EQ(formation::test::catch_precondition([&] { (void)time_function::linear(0, inf); }).field,
            "rate");
  EXPECT_EQ(
      formation::test::catch_precondition([&] { (void)time_function::sine(0, 1, nan, 0); }).field,
      "omega");
}

}  // namespace
