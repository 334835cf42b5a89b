#pragma once
// EXPECT_NEAR for Eigen matrices and vectors, real or complex.
//
// On failure both sides are printed in full precision together with the
// largest absolute entry-wise difference and where it occurs. Shapes are
// compared first; a NaN anywhere in either side is a failure (never "near").
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>
#include <string>

namespace formation::test {

namespace detail {

inline std::string format_matrix(const Eigen::MatrixXcd& m) {
  const Eigen::IOFormat fmt(Eigen::FullPrecision, 0, ", ", "\n", "    [", "]");
  std::ostringstream out;
  out << m.format(fmt);
  return out.str();
}

template <class Derived>
Eigen::MatrixXcd to_complex(const Eigen::MatrixBase<Derived>& m) {
  return m.derived().eval().template cast<std::complex<double>>();
}

}  // namespace detail

// Passes when a and b have the same shape and every |a_ij − b_ij| ≤ tol.
template <class DerivedA, class DerivedB>
::testing::AssertionResult matrices_near_format(const char* a_expr, const char* b_expr,
                                                const char* tol_expr,
                                                const Eigen::MatrixBase<DerivedA>& a,
                                                const Eigen::MatrixBase<DerivedB>& b, double tol) {
  const Eigen::MatrixXcd lhs = detail::to_complex(a);
  const Eigen::MatrixXcd rhs = detail::to_complex(b);
  if (lhs.rows() != rhs.rows() || lhs.cols() != rhs.cols()) {
    return ::testing::AssertionFailure()
           << "shape mismatch: " << a_expr << " is " << lhs.rows() << "x" << lhs.cols() << " but "
           << b_expr << " is " << rhs.rows() << "x" << rhs.cols() << "\n"
           << a_expr << " =\n"
           << detail::format_matrix(lhs) << "\n"
           << b_expr << " =\n"
           << detail::format_matrix(rhs);
  }
  double max_diff = 0.0;
  Eigen::Index worst_row = -1;
  Eigen::Index worst_col = -1;
  bool ok = true;
  for (Eigen::Index j = 0; j < lhs.cols(); ++j) {
    for (Eigen::Index i = 0; i < lhs.rows(); ++i) {
      double diff = std::abs(lhs(i, j) - rhs(i, j));
      if (std::isnan(diff)) diff = std::numeric_limits<double>::infinity();
      if (!(diff <= tol)) ok = false;
      if (worst_row < 0 || diff > max_diff) {
        max_diff = diff;
        worst_row = i;
        worst_col = j;
      }
    }
  }
  if (ok) return ::testing::AssertionSuccess();
  std::ostringstream where;
  where.precision(17);
  where << "max |" << a_expr << " - " << b_expr << "| = " << max_diff << " at (" << worst_row
        << ", " << worst_col << "), tolerance " << tol_expr << " = " << tol;
  return ::testing::AssertionFailure() << where.str() << "\n"
                                       << a_expr << " =\n"
                                       << detail::format_matrix(lhs) << "\n"
                                       << b_expr << " =\n"
                                       << detail::format_matrix(rhs);
}

template <class DerivedA, class DerivedB>
::testing::AssertionResult matrices_near(const Eigen::MatrixBase<DerivedA>& a,
                                         const Eigen::MatrixBase<DerivedB>& b, double tol) {
  return matrices_near_format("a", "b", "tol", a, b, tol);
}

}  // namespace formation::test

#define EXPECT_MATRIX_NEAR(a, b, tol) \
  EXPECT_PRED_FORMAT3(::formation::test::matrices_near_format, a, b, tol)
#define ASSERT_MATRIX_NEAR(a, b, tol) \
  ASSERT_PRED_FORMAT3(::formation::test::matrices_near_format, a, b, tol)
