#pragma once
// Pairings of transformed coordinates and agents for the diagonal
// stabilizer (docs/stabilizers.md).
//
// A pairing σ (a permutation of 0..n−1) lets coordinate k be driven by the
// error of agent σ[k]: ξ̇_k = −d_k e_{σ(k)}, i.e. ξ̇ = −D P e with
// (P e)_k = e_{σ(k)} (P_{k,σ(k)} = 1). Then K_z = Φ⁻¹DP = A·D·P and
// K_ξ = DPΦ⁻¹, and eig(K_z) = eig(D·PA): the stabilizer of docs/mathematics.md §3 runs
// unchanged on the row-permuted B = PA, B_{k,j} = A_{σ(k),j}, whose diagonal
// is A_{σ(k),k}. The identity is the pairing of docs/mathematics.md §2.
//
// The matched pairing maximises Π_k |A_{σ(k),k}| (static pivoting in the
// manner of Duff and Koster): the assignment problem on the costs
// c_{k,j} = −log|A_{j,k}|, with zero entries forbidden.
#include <limits>
#include <string>
#include <vector>

#include "formation/core/interrupt.hpp"
#include "formation/core/linalg.hpp"

namespace formation::core {

// True when `sigma` holds each of 0..n−1 exactly once.
[[nodiscard]] bool is_permutation(const std::vector<int>& sigma, int n);
// 0, 1, …, n−1.
[[nodiscard]] std::vector<int> identity_pairing(int n);
[[nodiscard]] bool is_identity(const std::vector<int>& sigma) noexcept;
// Throws precondition_error(field) unless sigma is a permutation of 0..n−1.
void require_pairing(const std::vector<int>& sigma, int n, const char* field);

// B = PA: B_{k,j} = A_{σ(k),j}.
[[nodiscard]] cmatrix permuted_rows(const cmatrix& a, const std::vector<int>& sigma);
// (P e)_k = e_{σ(k)}, and its inverse (Pᵀ x)_{σ(k)} = x_k.
[[nodiscard]] cvector apply_pairing(const std::vector<int>& sigma, const cvector& e);
[[nodiscard]] cvector apply_pairing_transpose(const std::vector<int>& sigma, const cvector& x);
// K_z = A·D·P: column σ(k) of K_z is d_k times column k of A.
[[nodiscard]] cmatrix paired_gain(const cmatrix& inverse, const cvector& d,
                                  const std::vector<int>& sigma);

// Σ_k log|A_{σ(k),k}| (−∞ when an entry is zero).
[[nodiscard]] double log_pairing_product(const cmatrix& inverse, const std::vector<int>& sigma);

struct pairing_matches {
  // Maximisers of Π_k |A_{σ(k),k}|, σ[k] = the agent driving coordinate k.
  // The assignment's own optimum comes first; the others are the ties
  // (every perfect matching on the edges whose reduced cost is within
  // tie_tolerance, so their products agree with the first within a
  // relative n·tie_tolerance). Empty when no perfect matching exists.
  std::vector<std::vector<int>> optima;
  double log_product = -std::numeric_limits<double>::infinity();  // of optima.front()
  bool more_ties = false;  // the enumeration stopped at max_optima
  // Why no pairing exists: a set of coordinates whose nonzero entries lie
  // in the rows of fewer agents (Hall's condition fails, det A = 0).
  std::string reason;

  [[nodiscard]] bool found() const noexcept { return !optima.empty(); }
};

// Reduced costs −log|A_{j,k}| − u_k − v_j at or below this count as tight.
inline constexpr double tie_tolerance = 1e-9;

// The maximum-product matching of |A| by shortest augmenting paths with
// potentials (Hungarian / Jonker–Volgenant), O(n³); with max_optima > 1
// also up to that many tied optima. `inverse` is A = Φ⁻¹ (square, finite).
// `stop` is asked once per augmenting path.
[[nodiscard]] pairing_matches matched_pairing(const cmatrix& inverse, int max_optima = 1,
                                              const interrupt& stop = {});

}  // namespace formation::core
