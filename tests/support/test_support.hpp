#pragma once
// Small shared helpers of the core tests: seeded random inputs, an independent
// eigenvalue computation and checks of precondition_error.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cctype>
#include <complex>
#include <functional>
#include <initializer_list>
#include <random>
#include <string>

#include "formation/core/error.hpp"

namespace formation::test {

using cplx = std::complex<double>;

inline double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

inline cplx random_complex(std::mt19937_64& rng, double lo = -1.0, double hi = 1.0) {
  return {uniform(rng, lo, hi), uniform(rng, lo, hi)};
}

inline Eigen::MatrixXcd random_cmatrix(std::mt19937_64& rng, Eigen::Index rows, Eigen::Index cols) {
  Eigen::MatrixXcd m(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) m(i, j) = random_complex(rng);
  return m;
}

inline Eigen::VectorXcd random_cvector(std::mt19937_64& rng, Eigen::Index n) {
  Eigen::VectorXcd v(n);
  for (Eigen::Index i = 0; i < n; ++i) v(i) = random_complex(rng);
  return v;
}

// Eigenvalues by Eigen's complex Schur decomposition: independent of the code
// under test.
// (Defined in test_support.cpp: instantiated once for the whole suite.)
Eigen::VectorXcd reference_eigenvalues(const Eigen::MatrixXcd& m);

// Determinant by full-pivoting LU: independent of the code under test.
cplx reference_determinant(const Eigen::MatrixXcd& m);

inline std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// True when `text` contains (case-insensitively) at least one of `options`.
inline bool contains_any(const std::string& text, std::initializer_list<const char*> options) {
  const std::string t = lower(text);
  return std::any_of(options.begin(), options.end(),
                     [&](const char* o) { return t.find(lower(o)) != std::string::npos; });
}

struct caught_precondition {
  bool thrown = false;
  std::string field;
  std::string message;
};

// Runs `f`, which must throw formation::core::precondition_error (anything
// else, or nothing, is recorded as a test failure by the caller).
inline caught_precondition catch_precondition(const std::function<void()>& f) {
  caught_precondition result;
  try {
    f();
  } catch (const formation::core::precondition_error& e) {
    result.thrown = true;
    result.field = e.field();
    result.message = e.what();
  }
  return result;
}

}  // namespace formation::test
