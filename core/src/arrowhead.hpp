#pragma once
// Internal: the spectrum of a matrix bordered by one row and one column, in
// the eigenbasis of the matrix it borders (docs/stabilizers.md §7). With
// M = X diag(λ) X⁻¹, the bordered matrix [[M, b], [δ cᵀ, δ a]] is similar,
// through diag(X, 1), to the arrowhead
//
//   H = [ diag(λ)   u  ]     u = X⁻¹ b,  v = Xᵀ c,
//       [ δ vᵀ     δ a ]
//
// whose eigenvalues are the k + 1 roots of
//   p(μ) = f(μ) Π (μ − λ_i),   f(μ) = δ (a + Σ u_i v_i / (μ − λ_i)) − μ,
// and whose eigenvectors are known in closed form. The stabilizer search
// evaluates its trial steps this way in O(k²) instead of an O(k³) eigen-solve.
#include <optional>

#include "formation/core/linalg.hpp"

namespace formation::core::detail {

struct arrowhead {
  cvector lambda;  // the bordered matrix's eigenvalues, k
  cvector u;       // X⁻¹ b
  cvector v;       // Xᵀ c
  complex delta;   // the scale of the new row
  complex a;       // the new diagonal entry, before scaling by δ
};

// The k + 1 eigenvalues of H by the Aberth–Ehrlich simultaneous iteration on
// p, started from `start` (k + 1 values, e.g. a first-order prediction).
// nullopt when the iteration does not settle within its budget: the caller
// then solves the eigenvalue problem directly.
[[nodiscard]] std::optional<cvector> arrowhead_eigenvalues(const arrowhead& h,
                                                           const cvector& start);

// Right eigenvectors (columns of `right`, unit length) and left ones (rows
// of `left`, scaled so that left · right = I) of H for its eigenvalues `mu`.
struct arrowhead_basis {
  cmatrix right;
  cmatrix left;
};
[[nodiscard]] arrowhead_basis arrowhead_eigenvectors(const arrowhead& h, const cvector& mu);

}  // namespace formation::core::detail
