#include "formation/core/linalg.hpp"

#include <Eigen/SVD>
#include <cmath>
#include <limits>
#include <string>

#include "formation/core/error.hpp"

namespace formation::core {

bool is_real(const cmatrix& m) { return (m.imag().array() == 0.0).all(); }
bool is_real(const cvector& v) { return (v.imag().array() == 0.0).all(); }

namespace {
template <class M>
void require_finite_impl(const M& m, std::string_view field) {
  for (Eigen::Index j = 0; j < m.cols(); ++j) {
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
      const complex v = m(i, j);
      if (!std::isfinite(v.real()) || !std::isfinite(v.imag())) {
        const std::string where =
            m.cols() == 1 ? std::to_string(i) : std::to_string(i) + "/" + std::to_string(j);
        throw precondition_error(std::string(field) + "/" + where,
                                 std::string(field) + " has a non-finite entry at " +
                                     (m.cols() == 1 ? "index " : "row/column ") + where);
      }
    }
  }
}
}  // namespace

void require_finite(const cmatrix& m, std::string_view field) { require_finite_impl(m, field); }
void require_finite(const cvector& v, std::string_view field) { require_finite_impl(v, field); }

void require_square(const cmatrix& m, std::string_view field) {
  if (m.rows() != m.cols()) {
    throw precondition_error(std::string(field), std::string(field) + " must be square, got " +
                                                     std::to_string(m.rows()) + "x" +
                                                     std::to_string(m.cols()));
  }
  if (m.rows() < 2) {
    throw precondition_error(std::string(field), std::string(field) +
                                                     " must describe at least 2 agents, got n = " +
                                                     std::to_string(m.rows()));
  }
}

// Singular values by divide and conquer (BDCSVD, which itself takes the
// Jacobi SVD below 16 columns): O(n³) with a constant far below the
// one-sided Jacobi SVD's at large n, where it was the bulk of building a
// transform; a real matrix in real arithmetic, several times cheaper again.
// Every singular value in the core is computed here, so that Eigen's SVD is
// compiled once.
rvector singular_values(const cmatrix& m) {
  return is_real(m) ? Eigen::BDCSVD<rmatrix>(m.real()).singularValues()
                    : Eigen::BDCSVD<cmatrix>(m).singularValues();
}

double condition_number(const cmatrix& m) {
  const rvector s = singular_values(m);
  const double smallest = s(s.size() - 1);
  if (smallest == 0.0) return std::numeric_limits<double>::infinity();
  return s(0) / smallest;
}

}  // namespace formation::core
