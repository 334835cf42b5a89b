#pragma once
// Internal: the constructive step of docs/mathematics.md §3 for an A with
// structural zeros (docs/stabilizers.md §10). Ordered by the strongly
// connected components of its graph (an edge i → j for every nonzero
// a_ij), a principal block A_SS is block triangular, and the eigenvalues of
// D_S A_SS are those of its diagonal blocks. A step that adds the index j
// changes one component only: the union of j with every component that j
// reaches and that reaches j. A trial of that step costs an eigen-solve of
// that component alone, the others keep their eigenvalues, so every
// remaining index is tried with true eigenvalues, without the greedy
// search's first-order screen.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "formation/core/interrupt.hpp"
#include "formation/core/linalg.hpp"

namespace formation::core::detail {

// The search gives up once the trial eigen-solves of one draw have cost
// this many n³ (Σ m³ over trial blocks of m indices): a Jacobi transform in
// the paper's chain order takes 14 to 28 n³ a draw at n = 30 to 200; a
// nearly dense A would take O(n²) n³ and is left to the greedy search.
inline constexpr double component_work_per_n3 = 40.0;

// One run of the search: t on the lattice 2^(q/2), scanned every
// `grid_spacing` points, and the order among steps whose ρ ties (a hash of
// the index and `tie_seed`). ρ after the search moves by tens of percent
// with either (docs/stabilizers.md §10), so the search makes each of
// component_draws and keeps the largest ρ.
struct component_draw {
  int grid_spacing = 3;
  unsigned tie_seed = 1;
};
inline constexpr std::array<component_draw, 4> component_draws{{{3, 1}, {7, 1}, {3, 2}, {7, 2}}};

// True when an off-diagonal entry of `a` counts as zero (sparsity_pattern.hpp):
// only then can a principal block be reducible.
[[nodiscard]] bool has_structural_zeros(const cmatrix& a);

struct component_d {
  cvector d;
  std::vector<int> ordering;  // the indices in the order they were added
  double ratio = 0.0;         // ρ of DA, from the spectra of its components
};

// The D of the best draw, with every eigenvalue of DA in the open right
// half plane; nullopt (with `reason`) when no draw finds one. A draw that
// passes its work budget ends the search (the others would too): the best
// D of the draws before it is returned. `stop` is asked between trials.
template <class Scalar>
[[nodiscard]] std::optional<component_d> component_search(const cmatrix& a, const interrupt& stop,
                                                          std::string& reason);

extern template std::optional<component_d> component_search<double>(const cmatrix&,
                                                                    const interrupt&, std::string&);
extern template std::optional<component_d> component_search<complex>(const cmatrix&,
                                                                     const interrupt&,
                                                                     std::string&);

}  // namespace formation::core::detail
