#pragma once
// Vocabulary types and small checks shared by the whole core.
#include <Eigen/Core>
#include <complex>
#include <string_view>

namespace formation::core {

using complex = std::complex<double>;
using cvector = Eigen::VectorXcd;
using cmatrix = Eigen::MatrixXcd;
using rvector = Eigen::VectorXd;
using rmatrix = Eigen::MatrixXd;

// True when every imaginary part is exactly zero.
[[nodiscard]] bool is_real(const cmatrix& m);
[[nodiscard]] bool is_real(const cvector& v);

// Throws precondition_error(field) unless every entry is finite.
void require_finite(const cmatrix& m, std::string_view field);
void require_finite(const cvector& v, std::string_view field);

// Throws precondition_error(field) unless m is square with at least 2 rows.
void require_square(const cmatrix& m, std::string_view field);

// The singular values of m, largest first (real arithmetic when m is real).
[[nodiscard]] rvector singular_values(const cmatrix& m);

// 2-norm condition number sigma_max / sigma_min (infinity when singular).
[[nodiscard]] double condition_number(const cmatrix& m);

}  // namespace formation::core
