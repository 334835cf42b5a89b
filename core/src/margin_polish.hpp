#pragma once
// Internal: local ascent of the scale-free margin ρ over the d_i (docs/mathematics.md §3).
#include <limits>

#include "formation/core/interrupt.hpp"
#include "formation/core/linalg.hpp"

namespace formation::core::detail {

struct polish_options {
  bool phases = false;  // also move arg d_i (complex D); magnitudes only otherwise
  int max_iterations = 40;
  interrupt stop;  // asked before every eigen-solve
  // Consecutive iterations without a better ρ after which the polish stops.
  int max_failures = std::numeric_limits<int>::max();
};

// Returns d' with ρ(d') ≥ ρ(d); a step is kept only when the margin recomputed
// from scratch improves, so the polish can never make D worse.
[[nodiscard]] cvector polish_margin(const cmatrix& inverse, const cvector& d,
                                    const polish_options& options);

}  // namespace formation::core::detail
