#pragma once
// Internal: a second start for the lq descent (objectives.hpp, docs/stabilizers.md
// "lq"). The margin construction often leaves the descent in a basin whose
// gains alternate between large and small; this start grades the gains
// along a chain instead.
#include <optional>

#include "formation/core/interrupt.hpp"
#include "formation/core/linalg.hpp"

namespace formation::core::detail {

// The construction of docs/mathematics.md §3 along the nested ordering π of M
// (transform_analysis.hpp) with the largest steps that keep every leading
// block stable: d_{π(k)} = c_k·s̄_k/|s_k| with s_k the k-th pivot, c_0 = 1
// and c_k the largest c_{k−1}·0.7^j (j ≥ 0) for which every eigenvalue of
// D(π_≤k)·M(π_≤k, π_≤k) has Re λ above the rounding threshold. So the
// gains fall along π no faster than stability demands. D·M is then stable.
// nullopt when M has no nested ordering, or some c_k would fall below
// 1e-12. Costs Σ_k (1 + j_k)·O(k³); `stop` is asked before every eigen-solve.
[[nodiscard]] std::optional<cvector> chain_start(const cmatrix& m, const interrupt& stop);

}  // namespace formation::core::detail
