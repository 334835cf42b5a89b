#pragma once
// Eigenvalues and the scale-free eigenvalue ratio ρ (docs/stabilizers.md). ρ is not a
// robustness margin: quality.hpp reports those (stability radius, delay
// margin, sampling limit).
#include "formation/core/linalg.hpp"

namespace formation::core {

// Eigenvalues of a square matrix; uses the real Schur form when m is real.
[[nodiscard]] cvector eigenvalues(const cmatrix& m);
[[nodiscard]] cvector eigenvalues(const rmatrix& m);

// Eigenvalues of diag(d)·A and of A·diag(d), solved as those of the similar
// matrices diag(d/√|d|)·A·diag(√|d|) and diag(√|d|)·A·diag(d/√|d|)
// (docs/stabilizers.md §9). When d spans decades, the rows of diag(d)·A
// do too, and a backward-stable solve then carries an error of ε‖diag(d)·A‖
// into the eigenvalues the small rows decide; the similar matrix is scaled
// as √|d_i d_j| |a_ij| and keeps them (a zero d_i counts as 1 in the roots).
[[nodiscard]] cvector eigenvalues_of_scaled_rows(const cvector& d, const cmatrix& a);
[[nodiscard]] cvector eigenvalues_of_scaled_columns(const cmatrix& a, const cvector& d);

struct spectrum_summary {
  cvector eigenvalues;
  double min_real_part = 0.0;     // min Re λ: the convergence rate
  double max_modulus = 0.0;       // max |λ|
  double eigenvalue_ratio = 0.0;  // ρ = min Re λ / max |λ|, invariant under scaling
};

[[nodiscard]] spectrum_summary summarize(cvector eigenvalues);

// ρ of a set of eigenvalues; -infinity for an empty or all-zero set.
[[nodiscard]] double eigenvalue_ratio(const cvector& eigenvalues);

// min Re λ must exceed this to count as positive: eigenvalues computed in
// double precision carry an error of order n·ε·max|λ| (backward stability),
// so anything smaller is indistinguishable from the imaginary axis.
[[nodiscard]] double stability_threshold(const cvector& eigenvalues);

}  // namespace formation::core
