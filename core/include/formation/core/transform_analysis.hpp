#pragma once
// What a user needs to know about A = Φ⁻¹ before stabilizing it (docs/mathematics.md §3).
#include <optional>
#include <vector>

#include "formation/core/interrupt.hpp"
#include "formation/core/transform.hpp"

namespace formation::core {

// The diagonal of PA for a pairing σ: Σ_k log|A_{σ(k),k}| (−∞ when an
// entry is zero) and min_k |A_{σ(k),k}| / max|A| (0 when one is).
struct pairing_diagonal {
  double log_product = 0.0;
  double smallest_relative = 0.0;
};

struct transform_analysis {
  cmatrix inverse;         // A = Φ⁻¹
  cvector leading_minors;  // det A_k, k = 1..n
  std::vector<std::optional<complex>>
      pivots;                          // s_k = det A_k / det A_{k-1}; empty where det A_{k-1} = 0
  std::vector<bool> minor_vanishes;    // det A_k is zero to working precision
  bool leading_minors_vanish = false;  // some leading minor vanishes
  cvector inverse_eigenvalues;         // eig(Φ⁻¹)
  double condition_number = 1.0;       // of Φ (equal to that of Φ⁻¹)
  // An ordering π whose leading principal minors of P A Pᵀ are all nonzero,
  // from symmetric pivoting: the natural next index is kept while its pivot
  // is nonzero (so π is the identity when the natural order works), otherwise
  // the remaining index with the largest Schur-complement diagonal is taken.
  // Empty when every remaining pivot vanishes at some step (this greedy
  // search is not exhaustive: another ordering may still exist).
  std::optional<std::vector<int>> nested_ordering;
  cvector nested_pivots;  // pivots along nested_ordering
  // The pairing (pairing.hpp) "matched" starts from: the first maximum-product
  // matching σ of |A|, coordinate k driven by agent σ[k]; empty when none
  // exists (A singular by its zero pattern). What it gains over the given
  // pairing (the identity) is measured on the diagonal the construction
  // starts from, A_{σ(k),k} against A_kk.
  std::vector<int> matched_pairing;
  pairing_diagonal given_diagonal;
  pairing_diagonal matched_diagonal;
};

// An ordering π whose leading principal minors of A(π, π) are all nonzero,
// with the pivots s_k = det A_k / det A_{k−1} along it (transform_analysis:
// nested_ordering says how it is chosen); nullopt when the greedy choice
// runs out of nonzero pivots. O(n³); `stop` is asked every 16 rows.
struct nested_elimination {
  std::vector<int> ordering;
  cvector pivots;
};
[[nodiscard]] std::optional<nested_elimination> nested_ordering(const cmatrix& a,
                                                                const interrupt& stop = {});

// `stop` is asked between the rows of the eliminations, between the
// leading blocks of the O(n⁴) path and before the spectrum.
[[nodiscard]] transform_analysis analyze(const transform& t, const interrupt& stop = {});

// The same analysis for any square matrix A (assumed to be Φ⁻¹).
[[nodiscard]] transform_analysis analyze_inverse(const cmatrix& inverse,
                                                 const interrupt& stop = {});

// How many leading pivots of A, by elimination without row exchanges, are
// nonzero before the first that vanishes (n when none does). The leading
// minors past that point cost O(n⁴) instead of O(n³) (see analyze), which
// is what a caller estimating the work of an analysis needs to know; this
// costs one O(n³) elimination.
[[nodiscard]] int nonzero_leading_pivots(const cmatrix& a, const interrupt& stop = {});

// |pivot| at or below this is treated as zero for a matrix with entries of
// magnitude up to `scale`.
[[nodiscard]] double zero_pivot_tolerance(double scale, int n);

}  // namespace formation::core
