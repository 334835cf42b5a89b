#pragma once
// Internal: the construction of docs/mathematics.md §3 taken a level of
// indices at a time (§3, "Levels"). A level L is a set of indices on which
// the current Schur complement M is triangular up to a symmetric
// permutation, with a nonzero diagonal: D_L = c^ℓ·diag(1/m_ii) puts every
// eigenvalue of D_L M_LL at exactly c^ℓ. With one small c the levels are
// time scales: the eigenvalues of DA tend to c^ℓ, level by level, as c → 0.
// A few c are tried with true eigenvalues, O(n³) each, instead of the
// greedy search's O(n⁴). Jacobi transforms in the paper's chain order have
// two levels (docs/stabilizers.md §8).
#include <optional>
#include <vector>

#include "formation/core/interrupt.hpp"
#include "formation/core/linalg.hpp"

namespace formation::core::detail {

// One level: indices of A and the diagonal of the Schur complement there
// (the pivots, all nonzero).
struct level {
  std::vector<int> indices;
  cvector pivots;
};

struct level_d {
  cvector d;
  std::vector<int> ordering;  // the indices, level by level
  int levels = 0;
  double min_real_part = 0.0;  // of eig(DA), from the trial that chose it
  double ratio = 0.0;          // ρ of that trial
};

// Levels past this many are not tried: the slowest eigenvalues sit near
// c^(levels − 1), and ρ with them.
inline constexpr int max_levels = 3;

// The partition of 0 … n−1 into levels, the first one of A itself, each next
// one of the Schur complement of A over the levels before; empty when more
// than max_levels would be needed (or a remainder has no nonzero diagonal
// entry). `stop` is asked once per level.
[[nodiscard]] std::vector<level> triangular_levels(const cmatrix& a, const interrupt& stop);

// The best such D by ρ over the trial c, when one of them has every
// eigenvalue of DA in the open right half plane; nullopt otherwise.
// `stop` is asked between eigen-solves.
[[nodiscard]] std::optional<level_d> level_candidate(const cmatrix& a, const interrupt& stop);

}  // namespace formation::core::detail
