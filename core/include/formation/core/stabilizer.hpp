#pragma once
// Diagonal stabilizing matrices for single integrators (docs/mathematics.md §3).
#include <functional>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "formation/core/interrupt.hpp"
#include "formation/core/transform.hpp"
#include "formation/core/verification.hpp"

namespace formation::core {

// Which field D lives in. `automatic`: real when Φ is real, complex otherwise.
// (Enumerators are not named `real`/`complex` so as not to shadow core::complex.)
enum class field { automatic, real_numbers, complex_numbers };

// Which agent's error drives each transformed coordinate (pairing.hpp,
// docs/stabilizers.md): ξ̇_k = −d_k e_{σ(k)}, K_z = Φ⁻¹DP, and the
// construction runs on PΦ⁻¹.
//  given: σ = identity, coordinate k by agent k (docs/mathematics.md §2).
//  matched: the maximum-product matchings of |Φ⁻¹| (up to
//    matched_pairing_ties of them) and the identity. For n ≤
//    swap_search_up_to each is stabilized and the best kept by
//    pairing_score (so never worse than given by it), then up to
//    max_pairing_swaps swaps of two entries of σ are tried, each kept when
//    it lowers the score by 1 % (each costs one construction). Above it the
//    first of them that is stabilized is taken, in that order.
//  explicit_sigma: stabilizer_options::explicit_pairing.
enum class pairing_choice { given, matched, explicit_sigma };

inline constexpr int matched_pairing_ties = 8;
// A swap breaks the structure that made PA easy, so its construction costs
// several times the matched one's (Jacobi n = 40: 0.1–0.8 s each): the
// swaps stop at n = 24.
inline constexpr int swap_search_up_to = 24;

// The searches over orderings of the construction (docs/stabilizers.md
// §10): the component search, for an A with structural zeros, O(n³) by its
// work budget; the greedy search, O(n⁴).
enum class search_kind { components, greedy };

struct stabilizer_options {
  field requested_field = field::automatic;
  pairing_choice pairing = pairing_choice::given;
  // σ for pairing_choice::explicit_sigma (a permutation of 0..n−1); must be
  // empty for the other choices.
  std::vector<int> explicit_pairing;
  // Swaps tried after the matched pairing (0: none).
  int max_pairing_swaps = 8;
  // When set (> 0), D is scaled so that min Re λ(DΦ⁻¹) equals it.
  std::optional<double> rate;
  // How many candidate indices per step are searched with true eigenvalues
  // after the first-order screen of all of them.
  int screened_candidates = 3;
  // Run the local polish of the d_i (magnitudes, and phases when complex).
  bool polish = true;
  // Asked between eigen-solves of the search, the polish and the final
  // check; when it fires the call throws core::interrupted.
  interrupt stop;
  // Called with n, whether the arithmetic is real and which search, just
  // before a search over orderings starts (at once up to
  // unit_step_first_above agents, after a failed unit-step and level D
  // above): a caller with a work budget refuses the search there by
  // throwing. (After a level D that was found, search_after_levels is asked
  // instead.)
  std::function<void(int n, bool real, search_kind kind)> before_search;
  // Called with n and whether the arithmetic is real just before the level
  // D (O(n³), above unit_step_first_above after a failed unit-step D) is
  // tried: a caller with a work budget admits it there.
  std::function<void(int n, bool real)> before_levels;
  // Asked with n, whether the arithmetic is real and which search when a
  // level D was found: whether that search may also run (its D replaces the
  // level D when its ρ is larger). Unset: it runs.
  std::function<bool(int n, bool real, search_kind kind)> search_after_levels;
};

struct single_stabilizer {
  cvector d;                     // diagonal of D
  std::vector<int> ordering;     // indices in the order they were added
  std::vector<int> pairing;      // σ: coordinate k driven by agent σ[k] (identity for given)
  bool real = true;              // every d_i is real
  single_verification verified;  // recomputed from d alone, after construction
};

enum class failure_kind {
  proved_impossible,  // no diagonal D can exist; `reason` says why
  not_found,          // the search failed; a D may still exist
  gamma_too_small,    // double integrator: the caller's γ is at or below γ_min
};

struct no_stabilizer {
  failure_kind kind = failure_kind::not_found;
  std::string reason;
};

template <class T>
using stabilization = std::variant<T, no_stabilizer>;

// Above this n, the unit-step D (docs/mathematics.md §3 with every step but the last of
// size 1: D = diag(s̄_k/|s_k|, …, c·s̄_n/|s_n|²)) is tried first, in O(n³),
// then the level D (§3, "Levels"), also O(n³); the searches over
// orderings run only when both fail, or after a level D.
inline constexpr int unit_step_first_above = 64;
// Up to this n the greedy search also runs after a level D was found, for a
// larger ρ (docs/stabilizers.md §8), unless the component search found a
// D; past it the level D is taken as it is.
inline constexpr int level_search_up_to = 128;
// Up to this n the component search runs, when A has structural zeros
// (docs/stabilizers.md §10): beside the greedy search up to
// unit_step_first_above, after a level D or in place of the greedy search
// above.
inline constexpr int component_search_up_to = 256;

// `inverse` is A = Φ⁻¹ (square, finite; checked). A singular A or a zero
// diagonal is a proved impossibility, not an exception.
[[nodiscard]] stabilization<single_stabilizer> stabilize_single(
    const cmatrix& inverse, const stabilizer_options& options = {});
[[nodiscard]] stabilization<single_stabilizer> stabilize_single(
    const transform& t, const stabilizer_options& options = {});

// True when stabilize_single(t, options) (and so stabilize_double(t, …),
// whose D₁ it is) works in real arithmetic: a real
// Φ, or a weighted one whose base is real (its stabilizer is the base's,
// re-weighted), unless the complex field is requested. A caller's cost
// model prices the work by it.
[[nodiscard]] bool searches_in_real_arithmetic(const transform& t,
                                               const stabilizer_options& options = {});

// The figure by which the matched pairing picks among candidates (smaller
// is better): ‖P‖_F · min Re λ for the Lyapunov P of K_z = Φ⁻¹DP
// (K_zᴴP + PK_z = 2I), i.e. ‖P‖_F after scaling K_z to min Re λ = 1. It
// is ≥ 1 (x*Px = 1/Re λ for each eigenvector) and grows with the
// non-normality that makes ‖e^{−K_z t}‖ peak (docs/stabilizers.md). Over
// candidate pairings of random and Jacobi transforms (n = 6…13) it orders
// the transient peaks correctly for about 85 % of the pairs, the margin ρ
// for about 60 %. +∞ when K_z is not stable.
[[nodiscard]] double pairing_score(const cmatrix& inverse, const cvector& d,
                                   const std::vector<int>& pairing);

[[nodiscard]] std::string_view to_string(failure_kind kind) noexcept;

}  // namespace formation::core
