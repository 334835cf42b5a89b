#pragma once
// Internal: the structural zeros of a matrix, as the stabilizer's searches
// read them.
#include "formation/core/linalg.hpp"
#include "formation/core/transform_analysis.hpp"

namespace formation::core::detail {

using pattern = Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic>;

// The entries that count as nonzero: above the rounding that a Schur
// complement carries (zero_pivot_tolerance of its largest entry).
[[nodiscard]] inline pattern nonzero_pattern(const cmatrix& m) {
  const double tol = zero_pivot_tolerance(m.cwiseAbs().maxCoeff(), static_cast<int>(m.rows()));
  return m.cwiseAbs().array() > tol;
}

}  // namespace formation::core::detail
