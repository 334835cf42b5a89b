#pragma once
// The multiplicative inverse eigenvalue problem: given A = Φ⁻¹ and targets
// μ_1…μ_n, a diagonal D = diag(d) with eig(DA) = {μ_k} as multisets.
//
// Friedland (1977): over ℂ a solution exists whenever every principal minor
// of A is nonzero (in general n! of them, counted with multiplicity). Real
// solutions for a real A and a conjugate-closed spectrum need not exist.
//
// Method (docs/stabilizers.md). The residual is the eigenvalue one,
//   r_i(d) = λ_i(DA) − μ_π(i),
// π the pairing of computed eigenvalues with targets that minimises Σ|r_i|²
// (Hungarian algorithm, recomputed at every point), with the first-order
// eigenvalue derivatives
//   ∂λ_i/∂d_j = y_i[j] (A x_i)[j],   DA x_i = λ_i x_i,  Y = X⁻¹ (y_iᵀ x_i = 1),
// so J = Y ∘ (AX)ᵀ. Unlike matching characteristic-polynomial coefficients
// (or det(zI − DA) at sample points) it stays accurate for spread spectra
// at n ≈ 40, where the coefficient map is as ill-conditioned as Wilkinson's
// polynomial, and each evaluation is O(n³) (one eigen-decomposition and one
// inverse) instead of the O(n⁴) of det(μ_k I − DA) with its n LUs.
// From each start d₀:
//  1. continuation: the targets move from λ(D₀A) (where d₀ is a solution)
//     to μ along a straight line, tracked by secant predictor and Newton
//     corrector; then Newton polishes the end point;
//  2. otherwise damped Newton (backtracking on ‖r‖₂) from d₀ itself;
//  3. otherwise, for n ≤ 12, Newton on the characteristic polynomial at n
//     points around the targets, which stays smooth where eigenvalues
//     collide (real d turning a real pair into a complex one, and repeated
//     targets, i.e. Jordan blocks, where J is singular), then 1. polishes.
// Repeated targets: the computed eigenvalues of a multiplicity-m cluster
// are only accurate to about (ε‖DA‖)^(1/m) however exact d is, so the
// acceptance is then stated on the polynomial (see assignment::multiplicity).
//
// Limits: real d are found for small n with enough starts only (real
// solutions are a subset of the n! complex ones and continuation in real
// arithmetic stops where the real solution branch folds back); random real
// A at n = 40 gave neither a real nor a complex d from 16 starts each.
//
// Cost: every evaluation is one eigen-decomposition of DA, O(n³) (about
// 1.7 ms with eigenvectors for a complex 40×40 matrix on the development
// machine); one successful start at n = 40 took about 450 of them. A complex n = 40
// problem took 0.8–7 s wall-clock on a loaded 2-core machine with
// enough_solutions = 1 (1 to 5 starts); n ≤ 10 takes milliseconds.
// At most max_starts starts, each bounded by the caps of its phases.
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <variant>

#include "formation/core/interrupt.hpp"
#include "formation/core/linalg.hpp"

namespace formation::core {

struct assignment_options {
  // A solution is accepted when the matching distance between eig(DA) and
  // the targets is at most tolerance · max|μ_k| (tolerance alone when every
  // target is 0).
  double tolerance = 1e-9;
  // Newton runs from at most this many starts (structured ones first, then
  // seeded random ones), each for at most max_iterations steps.
  int max_starts = 16;
  int max_iterations = 60;
  // The search stops once this many distinct solutions were accepted; the
  // best-conditioned of them is returned.
  int enough_solutions = 3;
  // Real A with a conjugate-closed target list: a real d is searched for;
  // when none is found and this is false, the failure is
  // no_real_solution_found, otherwise a complex d is searched for next.
  bool allow_complex_for_real = false;
  // A Newton run is abandoned when some |d_j|·‖row j of A‖ exceeds
  // growth_limit · max|μ|: the iterates run off to infinity (targets that
  // are only a limit of reachable spectra, see no_assignment).
  double growth_limit = 1e6;
  // Seed of the random starts: the same inputs give the same answer.
  std::uint64_t seed = 0x6d75'6c74'6965'7670ULL;
  // Asked before every Newton iteration; throws core::interrupted.
  interrupt stop;
};

struct assignment {
  cvector d;          // diagonal of D
  bool real = false;  // every d_j is real (searched for in real arithmetic)
  // max_k |λ_k − μ_π(k)| for the bijection π that minimises that maximum
  // (the bottleneck matching distance, see matching_distance), λ = eig(DA)
  // recomputed from d.
  double residual = 0.0;
  // 2-norm condition number of the eigenvector matrix of DA with unit
  // columns: how far the computed eigenvalues can move under perturbations
  // of DA (Bauer–Fike); the smallest among the accepted solutions.
  double condition = 0.0;
  int starts_tried = 0;     // Newton runs started, over every phase
  int solutions_found = 0;  // distinct accepted solutions among them
  // Largest multiplicity among the targets (targets within tolerance·max|μ|
  // of each other count as one). With m > 1 the residual bound is
  // max(tolerance, tolerance^(1/m))·max|μ| and polynomial_residual must be
  // at most the tolerance: eigenvalues of a multiplicity-m cluster are only
  // computable to about (ε‖DA‖)^(1/m) however exact d is.
  int multiplicity = 1;
  // max_i |det(z_i I − DA) − Π_k(z_i − μ_k)| / |Π_k(z_i − μ_k)| at n points
  // z_i on a circle around the targets (n ≤ 12 only; empty beyond).
  std::optional<double> polynomial_residual;
};

enum class assignment_failure {
  proved_impossible,       // no diagonal D can exist; `reason` says why
  no_real_solution_found,  // real search failed and complex d was not allowed
  not_found,               // Newton failed from every start; a D may exist
};

struct no_assignment {
  assignment_failure kind = assignment_failure::not_found;
  std::string reason;
  // Smallest matching distance reached by any start (infinity when none ran).
  double best_residual = std::numeric_limits<double>::infinity();
  int starts_tried = 0;
};

using eigenvalue_assignment = std::variant<assignment, no_assignment>;

// `inverse` is A (square, n ≥ 2, finite), `targets` the n wanted eigenvalues
// (finite); precondition_error otherwise, and for options out of range.
[[nodiscard]] eigenvalue_assignment assign_eigenvalues(const cmatrix& inverse,
                                                       const cvector& targets,
                                                       const assignment_options& options = {});

// min over bijections π of max_k |a_k − b_π(k)|: a metric on multisets of
// equal size (bisection over the candidate distances, each checked by
// augmenting-path bipartite matching; O(n⁴ log n) at worst, cheap at
// n ≤ 100). precondition_error when the sizes differ.
[[nodiscard]] double matching_distance(const cvector& a, const cvector& b);

[[nodiscard]] std::string_view to_string(assignment_failure kind) noexcept;

}  // namespace formation::core
