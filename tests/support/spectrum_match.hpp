#pragma once
// Comparing two eigenvalue sets, which no solver returns in a canonical order.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <complex>
#include <limits>
#include <sstream>
#include <vector>

namespace formation::test {

// Passes when a and b have the same size and every element of a can be paired
// with a distinct element of b within tol (greedy nearest-neighbour matching,
// adequate for eigenvalues that are separated by more than tol).
inline ::testing::AssertionResult spectra_near_format(const char* a_expr, const char* b_expr,
                                                      const char* tol_expr,
                                                      const Eigen::VectorXcd& a,
                                                      const Eigen::VectorXcd& b, double tol) {
  auto dump = [&](std::ostringstream& out) {
    out.precision(17);
    out << "\n" << a_expr << " = {";
    for (Eigen::Index i = 0; i < a.size(); ++i) out << (i ? ", " : "") << a(i);
    out << "}\n" << b_expr << " = {";
    for (Eigen::Index i = 0; i < b.size(); ++i) out << (i ? ", " : "") << b(i);
    out << "}";
  };
  std::ostringstream out;
  if (a.size() != b.size()) {
    out << "size mismatch: " << a.size() << " vs " << b.size();
    dump(out);
    return ::testing::AssertionFailure() << out.str();
  }
  std::vector<bool> used(static_cast<std::size_t>(b.size()), false);
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    Eigen::Index best_j = -1;
    for (Eigen::Index j = 0; j < b.size(); ++j) {
      if (used[static_cast<std::size_t>(j)]) continue;
      const double dist = std::abs(a(i) - b(j));
      if (dist < best) {
        best = dist;
        best_j = j;
      }
    }
    if (best_j < 0 || !(best <= tol)) {
      out << "no partner within " << tol_expr << " = " << tol << " for " << a_expr << "(" << i
          << ") = " << a(i) << " (nearest unused at distance " << best << ")";
      dump(out);
      return ::testing::AssertionFailure() << out.str();
    }
    used[static_cast<std::size_t>(best_j)] = true;
  }
  return ::testing::AssertionSuccess();
}

}  // namespace formation::test

#define EXPECT_SPECTRA_NEAR(a, b, tol) \
  EXPECT_PRED_FORMAT3(::formation::test::spectra_near_format, a, b, tol)
#define ASSERT_SPECTRA_NEAR(a, b, tol) \
  ASSERT_PRED_FORMAT3(::formation::test::spectra_near_format, a, b, tol)
