#pragma once
// Internal: the cheap first try of stabilize_single (docs/mathematics.md §3 taken with
// unit steps). When the pivot signs alone already stabilize every leading
// block of A — A triangular but for its last row, as the Jacobi transform
// whose chain starts with the last agent — then
//   D = diag(s̄_1/|s_1|, …, s̄_{n−1}/|s_{n−1}|, c·s̄_n/|s_n|²)
// for a small c puts the last eigenvalue near c and moves the others by
// O(c). A few c are tried with true eigenvalues, O(n³) each, instead of the
// greedy search's O(n⁴).
#include <optional>

#include "formation/core/interrupt.hpp"
#include "formation/core/linalg.hpp"

namespace formation::core::detail {

struct unit_step_d {
  cvector d;
  double min_real_part = 0.0;  // of eig(DA), from the trial that chose it
};

// The best such D by margin ρ, when one of them has every eigenvalue of DA
// in the open right half plane; nullopt otherwise (a zero pivot, or none of
// the c works).
// `stop` is asked between the elimination's rows and between eigen-solves.
[[nodiscard]] std::optional<unit_step_d> unit_step_candidate(const cmatrix& a,
                                                             const interrupt& stop);

}  // namespace formation::core::detail
