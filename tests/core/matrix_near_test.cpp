// The test helpers themselves: they must fail when they should.
#include "support/matrix_near.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <complex>
#include <limits>
#include <string>

#include "support/spectrum_match.hpp"

namespace {

using formation::test::matrices_near;
using cplx = std::complex<double>;

TEST(MatrixNear, AcceptsEqualAndNearlyEqualMatrices) {
  Eigen::MatrixXd a(2, 2);
  a << 1.0, 2.0, 3.0, 4.0;
  Eigen::MatrixXd b = a;
  b(1, 0) += 1e-10;
  EXPECT_TRUE(matrices_near(a, a, 0.0));
  EXPECT_TRUE(matrices_near(a, b, 1e-9));
  EXPECT_MATRIX_NEAR(a, b, 1e-9);
}

TEST(MatrixNear, ComparesRealWithComplex) {
  Eigen::MatrixXd a(1, 2);
  a << 1.0, -2.0;
  Eigen::MatrixXcd b(1, 2);
  b << cplx(1.0, 0.0), cplx(-2.0, 0.0);
  EXPECT_MATRIX_NEAR(a, b, 0.0);
  b(0, 1) = cplx(-2.0, 1e-3);
  EXPECT_FALSE(matrices_near(a, b, 1e-4));
}

TEST(MatrixNear, FailsBeyondToleranceAndReportsBothSidesAndTheDifference) {
  Eigen::VectorXd a(3);
  a << 1.0, 2.0, 3.0;
  Eigen::VectorXd b = a;
  b(2) = 3.5;
  const ::testing::AssertionResult r = matrices_near(a, b, 0.1);
  EXPECT_FALSE(r);
  const std::string msg = r.message();
  EXPECT_NE(msg.find("0.5"), std::string::npos) << msg;     // the max difference
  EXPECT_NE(msg.find("3.5"), std::string::npos) << msg;     // the right side
  EXPECT_NE(msg.find("(2, 0)"), std::string::npos) << msg;  // where
}

TEST(MatrixNear, FailsOnShapeMismatchEvenWithTheSameEntries) {
  Eigen::MatrixXd row(1, 3);
  row << 1.0, 2.0, 3.0;
  Eigen::MatrixXd col = row.transpose();
  const ::testing::AssertionResult r = matrices_near(row, col, 1.0);
  EXPECT_FALSE(r);
  EXPECT_NE(std::string(r.message()).find("shape"), std::string::npos) << r.message();
  EXPECT_FALSE(matrices_near(Eigen::MatrixXd::Zero(2, 2), Eigen::MatrixXd::Zero(2, 3), 1.0));
}

TEST(MatrixNear, NaNIsNeverNear) {
  Eigen::VectorXd a = Eigen::VectorXd::Zero(2);
  Eigen::VectorXd b = a;
  b(0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(matrices_near(a, b, 1e300));
  EXPECT_FALSE(matrices_near(b, b, 1e300));
}

TEST(SpectraNear, MatchesRegardlessOfOrderAndFailsOnADifferentSet) {
  Eigen::VectorXcd a(3);
  a << cplx(1, 1), cplx(2, 0), cplx(-1, 3);
  Eigen::VectorXcd b(3);
  b << cplx(-1, 3), cplx(1, 1), cplx(2, 0);
  EXPECT_SPECTRA_NEAR(a, b, 1e-12);
  // A multiset differs: {1, 1, 2} is not {1, 2, 2}.
  Eigen::VectorXcd c(3);
  c << 1.0, 1.0, 2.0;
  Eigen::VectorXcd d(3);
  d << 1.0, 2.0, 2.0;
  EXPECT_FALSE(formation::test::spectra_near_format("c", "d", "tol", c, d, 1e-6));
  EXPECT_FALSE(formation::test::spectra_near_format("a", "c", "tol", a, c, 1e-6));
  EXPECT_FALSE(formation::test::spectra_near_format("a", "short", "tol", a, c.head(2), 1e-6));
}

}  // namespace
