#include "formation/core/stabilizer.hpp"

#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <sstream>

#include "component_search.hpp"
#include "formation/core/error.hpp"
#include "formation/core/pairing.hpp"
#include "formation/core/spectrum.hpp"
#include "formation/core/transform_analysis.hpp"
#include "greedy_builder.hpp"
#include "level_candidate.hpp"
#include "margin_polish.hpp"
#include "pairing_search.hpp"
#include "unit_step_candidate.hpp"

namespace formation::core {
namespace {

// Kuhn's augmenting paths over the nonzero entries: true when some
// permutation σ has every a(σ(k), k) ≠ 0. Without one, every term of the
// determinant's expansion vanishes: the matrix is singular exactly, as
// stored, whatever the rounding of its entries.
bool has_nonzero_transversal(const cmatrix& a) {
  const Eigen::Index n = a.rows();
  std::vector<Eigen::Index> row_of(static_cast<std::size_t>(n), -1);  // column → row
  std::vector<char> seen;
  const std::function<bool(Eigen::Index)> augment = [&](Eigen::Index row) {
    for (Eigen::Index col = 0; col < n; ++col) {
      if (a(row, col) == complex(0.0) || seen[static_cast<std::size_t>(col)]) continue;
      seen[static_cast<std::size_t>(col)] = 1;
      auto& owner = row_of[static_cast<std::size_t>(col)];
      if (owner < 0 || augment(owner)) {
        owner = row;
        return true;
      }
    }
    return false;
  };
  // The diagonal first: a matrix with no zero on it needs no search at all.
  std::vector<char> matched(static_cast<std::size_t>(n), 0);
  for (Eigen::Index k = 0; k < n; ++k) {
    if (a(k, k) != complex(0.0)) {
      row_of[static_cast<std::size_t>(k)] = k;
      matched[static_cast<std::size_t>(k)] = 1;
    }
  }
  for (Eigen::Index row = 0; row < n; ++row) {
    if (matched[static_cast<std::size_t>(row)]) continue;
    seen.assign(static_cast<std::size_t>(n), 0);
    if (!augment(row)) return false;
  }
  return true;
}

// Proved impossibilities (docs/mathematics.md §3), about the matrix A the controller
// uses, exactly as stored: A singular by its zero pattern, or every
// diagonal entry exactly zero, so that trace(DA) = 0 for every D.
std::optional<std::string> impossibility(const cmatrix& a) {
  if (!has_nonzero_transversal(a)) {
    return "inverse(Phi) is singular by its zero pattern (no permutation avoids its zero "
           "entries, so every term of its determinant vanishes): 0 is an eigenvalue of "
           "D*inverse(Phi) for every diagonal D";
  }
  if (a.diagonal().cwiseAbs().maxCoeff() == 0.0) {
    return "every diagonal entry of inverse(Phi) is zero, so trace(D*inverse(Phi)) = "
           "sum d_i a_ii = 0 for every diagonal D: the eigenvalues sum to zero and cannot all "
           "have positive real parts, with coordinate k driven by agent k (another pairing "
           "puts other entries on the diagonal)";
  }
  return std::nullopt;
}

// A is singular to working precision: no D could be verified in double
// precision, though one may exist for the exact matrix. Not a proof.
std::optional<std::string> numerically_singular(const cmatrix& a) {
  const double cond = condition_number(a);
  if (std::isfinite(cond) && cond <= transform::max_condition_number) return std::nullopt;
  std::ostringstream msg;
  msg << "inverse(Phi) is singular to working precision (condition number " << cond
      << "): no D can be verified in double precision";
  return msg.str();
}

// A finding that explains a failed search without proving anything: only
// diagonal entries at the level of rounding.
std::string tiny_diagonal_finding(const cmatrix& a) {
  const double largest = a.cwiseAbs().maxCoeff();
  const double diagonal = a.diagonal().cwiseAbs().maxCoeff();
  if (diagonal > zero_pivot_tolerance(largest, static_cast<int>(a.rows()))) return {};
  std::ostringstream msg;
  msg << "; the largest diagonal entry of inverse(Phi) is " << diagonal
      << ", at the level of rounding beside entries up to " << largest
      << ": a D, if one exists, must span many decades";
  return msg.str();
}

}  // namespace

std::string_view to_string(failure_kind kind) noexcept {
  switch (kind) {
    case failure_kind::proved_impossible:
      return "proved_impossible";
    case failure_kind::not_found:
      return "not_found";
    case failure_kind::gamma_too_small:
      return "gamma_too_small";
  }
  return "unknown";
}

namespace {

void require_valid(const cmatrix& inverse, const stabilizer_options& options) {
  require_square(inverse, "inverse");
  require_finite(inverse, "inverse");
  if (options.rate && !(std::isfinite(*options.rate) && *options.rate > 0.0)) {
    throw precondition_error("rate", "rate must be a finite positive number");
  }
  if (options.requested_field == field::real_numbers && !is_real(inverse)) {
    throw precondition_error("field",
                             "a real D is only constructed for a real transform "
                             "(the sign rule of docs/mathematics.md §3 needs real pivots)");
  }
  if (options.max_pairing_swaps < 0) {
    throw precondition_error("max_pairing_swaps", "max_pairing_swaps must be at least 0");
  }
  const int n = static_cast<int>(inverse.rows());
  if (options.pairing == pairing_choice::explicit_sigma) {
    require_pairing(options.explicit_pairing, n, "pairing");
  } else if (!options.explicit_pairing.empty()) {
    throw precondition_error(
        "pairing", "an explicit pairing is only read with pairing_choice::explicit_sigma");
  }
}

// A D found in O(n³) past unit_step_first_above: the unit-step D, else
// the level D. The unit-step D's spectrum is well conditioned, so the
// min Re λ of its trial scales it to a rate; the level D's is not (its
// eigenvalues move by a percent between solvers), so the solver that
// verifies it scales it.
struct direct_d {
  cvector d;
  std::vector<int> ordering;
  std::optional<double> unit_step_min_real_part;
  double ratio = 0.0;  // ρ of the level D (0 for the unit-step D)
};

// Past n = 64 the greedy search costs seconds and grows as n⁴; the
// unit-step D (unit_step_candidate.hpp) and then the level D
// (level_candidate.hpp) cost a few eigen-solves each, and the first that
// works is taken as it is, without the polish.
std::optional<direct_d> direct_candidate(const cmatrix& inverse, const stabilizer_options& options,
                                         bool real_inverse) {
  if (inverse.rows() <= unit_step_first_above) return std::nullopt;
  if (auto candidate = detail::unit_step_candidate(inverse, options.stop)) {
    std::vector<int> natural(static_cast<std::size_t>(inverse.rows()));
    std::iota(natural.begin(), natural.end(), 0);
    return direct_d{std::move(candidate->d), std::move(natural), candidate->min_real_part};
  }
  if (options.before_levels) options.before_levels(static_cast<int>(inverse.rows()), real_inverse);
  if (auto levels = detail::level_candidate(inverse, options.stop)) {
    return direct_d{std::move(levels->d), std::move(levels->ordering), std::nullopt, levels->ratio};
  }
  return std::nullopt;
}

using ordered_d = std::pair<cvector, std::vector<int>>;

// The greedy search of greedy_builder.hpp, in real arithmetic for a real A.
std::optional<ordered_d> greedy_search(const cmatrix& inverse, const stabilizer_options& options,
                                       bool real_inverse, std::string& reason) {
  return real_inverse
             ? detail::build<double>(inverse, options.screened_candidates, options.stop, reason)
             : detail::build<complex>(inverse, options.screened_candidates, options.stop, reason);
}

// The component search of component_search.hpp, when A has structural
// zeros and n ≤ component_search_up_to; nullopt otherwise.
std::optional<ordered_d> component_search(const cmatrix& inverse, bool real_inverse,
                                          const interrupt& stop) {
  if (inverse.rows() > component_search_up_to || !detail::has_structural_zeros(inverse)) {
    return std::nullopt;
  }
  std::string reason;
  auto found = real_inverse ? detail::component_search<double>(inverse, stop, reason)
                            : detail::component_search<complex>(inverse, stop, reason);
  if (!found) return std::nullopt;
  return ordered_d{std::move(found->d), std::move(found->ordering)};
}

double ratio_of(const ordered_d& found, const cmatrix& inverse) {
  return eigenvalue_ratio(eigenvalues_of_scaled_rows(found.first, inverse));
}

// After a level D, the component search and else, up to level_search_up_to,
// the greedy search, unless `search_after_levels` says no; a search's D
// replaces the level D when its ρ is larger (docs/stabilizers.md §8, §10:
// the level D's ρ trails both searches').
std::optional<ordered_d> search_past_levels(const cmatrix& inverse,
                                            const stabilizer_options& options, bool real_inverse,
                                            const direct_d& levels) {
  const int n = static_cast<int>(inverse.rows());
  if (levels.unit_step_min_real_part) return std::nullopt;
  auto allowed = [&](search_kind kind) {
    return !options.search_after_levels || options.search_after_levels(n, real_inverse, kind);
  };
  std::optional<ordered_d> searched;
  if (n <= component_search_up_to && detail::has_structural_zeros(inverse) &&
      allowed(search_kind::components)) {
    searched = component_search(inverse, real_inverse, options.stop);
  }
  if (!searched && n <= level_search_up_to && allowed(search_kind::greedy)) {
    std::string reason;
    searched = greedy_search(inverse, options, real_inverse, reason);
  }
  if (!searched) return std::nullopt;
  options.stop.check("the stabilizer search");
  if (!(ratio_of(*searched, inverse) > levels.ratio)) return std::nullopt;
  return searched;
}

// With no direct D: up to unit_step_first_above the greedy search and the
// component search both run and both results are candidates (the greedy
// search's ρ is mostly the larger below n ≈ 20, the component search's
// above); past it the component search is tried first and the greedy
// search only when it finds nothing (docs/stabilizers.md §10).
std::vector<ordered_d> search(const cmatrix& inverse, const stabilizer_options& options,
                              bool real_inverse, std::string& reason) {
  const int n = static_cast<int>(inverse.rows());
  auto announce = [&](search_kind kind) {
    if (options.before_search) options.before_search(n, real_inverse, kind);
  };
  std::vector<ordered_d> found;
  if (n <= unit_step_first_above) {
    announce(search_kind::greedy);
    if (auto greedy = greedy_search(inverse, options, real_inverse, reason)) {
      found.push_back(std::move(*greedy));
    }
  }
  if (n <= component_search_up_to && detail::has_structural_zeros(inverse)) {
    announce(search_kind::components);
    if (auto components = component_search(inverse, real_inverse, options.stop)) {
      found.push_back(std::move(*components));
    }
  }
  if (found.empty() && n > unit_step_first_above) {
    announce(search_kind::greedy);
    if (auto greedy = greedy_search(inverse, options, real_inverse, reason)) {
      found.push_back(std::move(*greedy));
    }
  }
  return found;
}

// The polish (margin_polish.hpp) of every candidate D; the one whose
// polished ρ is largest, as its position among the candidates and its
// polished D.
std::pair<std::size_t, cvector> polish_best(const cmatrix& inverse,
                                            const std::vector<ordered_d>& candidates,
                                            const stabilizer_options& options, bool complex_d) {
  // Each polish iteration costs an eigen-decomposition, O(n³): fewer of
  // them for large n keeps the polish a fraction of the construction.
  const double n = static_cast<double>(inverse.rows());
  const int iterations = n <= 40 ? 20 : std::max(8, static_cast<int>(20.0 * 1600.0 / (n * n)));
  // Past unit_step_first_above a polish that gains nothing in two
  // iterations rarely gains later: each further one costs O(n³) solves.
  const int failures = n > unit_step_first_above ? 2 : std::numeric_limits<int>::max();
  std::pair<std::size_t, cvector> best{0, cvector()};
  double best_ratio = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    cvector d = detail::polish_margin(inverse, candidates[i].first,
                                      {complex_d, iterations, options.stop, failures});
    options.stop.check("the margin polish");
    const double ratio = eigenvalue_ratio(eigenvalues_of_scaled_rows(d, inverse));
    if (ratio > best_ratio || i == 0) {
      best_ratio = ratio;
      best = {i, std::move(d)};
    }
  }
  return best;
}

// The candidate with the largest ρ, unpolished.
std::size_t largest_ratio(const cmatrix& inverse, const std::vector<ordered_d>& candidates) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < candidates.size(); ++i) {
    if (ratio_of(candidates[i], inverse) > ratio_of(candidates[best], inverse)) best = i;
  }
  return best;
}

// The construction of docs/mathematics.md §3 on `inverse` as given (the identity pairing).
stabilization<single_stabilizer> construct(const cmatrix& inverse,
                                           const stabilizer_options& options) {
  const bool real_inverse = is_real(inverse);
  options.stop.check("the stabilizer's impossibility check");
  if (auto reason = impossibility(inverse)) {
    return no_stabilizer{failure_kind::proved_impossible, *reason};
  }
  if (auto reason = numerically_singular(inverse)) {
    return no_stabilizer{failure_kind::not_found, *reason};
  }
  const bool complex_d = options.requested_field == field::complex_numbers || !real_inverse;

  std::optional<direct_d> direct = direct_candidate(inverse, options, real_inverse);
  std::vector<ordered_d> candidates;
  if (direct) {
    if (auto searched = search_past_levels(inverse, options, real_inverse, *direct)) {
      candidates.push_back(std::move(*searched));
    }
  }
  const bool taken_direct = direct && candidates.empty();
  std::optional<double> unit_step_min_real_part;
  if (taken_direct) {
    candidates.emplace_back(std::move(direct->d), std::move(direct->ordering));
    unit_step_min_real_part = direct->unit_step_min_real_part;
  }
  std::string reason;
  if (candidates.empty()) candidates = search(inverse, options, real_inverse, reason);
  if (candidates.empty())
    return no_stabilizer{failure_kind::not_found, reason + tiny_diagonal_finding(inverse)};
  // The unpolished D is verified only when the polished one cannot be
  // taken without comparing it: unstable, or without a certificate.
  std::optional<std::pair<std::size_t, cvector>> polished_d;
  if (options.polish && !taken_direct) {
    polished_d = polish_best(inverse, candidates, options, complex_d);
  }
  const ordered_d& built =
      candidates[polished_d ? polished_d->first : largest_ratio(inverse, candidates)];

  // The verified result for a diagonal: scaled to the requested rate, then
  // checked from scratch (eigenvalues and a Lyapunov certificate). The
  // scaling reuses min Re λ when it is already known.
  auto finish = [&](cvector d, std::optional<double> min_real_part = std::nullopt) {
    options.stop.check("the stabilizer's final check");
    if (options.rate) {
      if (!min_real_part) {
        min_real_part = eigenvalues_of_scaled_rows(d, inverse).real().minCoeff();
      }
      d *= *options.rate / *min_real_part;
    }
    single_stabilizer out;
    out.verified = verify_single(inverse, d, options.stop);
    out.real = is_real(d);
    out.d = std::move(d);
    out.ordering = built.second;
    return out;
  };
  std::optional<single_stabilizer> polished;
  if (polished_d) polished = finish(std::move(polished_d->second));
  // The polish drives eigenvalues together; keep its result unless that
  // cost the Lyapunov certificate the unpolished D had.
  single_stabilizer out;
  if (polished && polished->verified.stable && polished->verified.certificate.certified) {
    out = std::move(*polished);
  } else {
    out = finish(built.first, unit_step_min_real_part);
    if (polished && polished->verified.stable && !out.verified.certificate.certified) {
      out = std::move(*polished);
    }
  }
  if (!out.verified.stable) {
    return no_stabilizer{failure_kind::not_found,
                         "the constructed D failed the independent eigenvalue check "
                         "(min Re lambda = " +
                             std::to_string(out.verified.min_real_part) + ")"};
  }
  return out;
}

}  // namespace

stabilization<single_stabilizer> stabilize_single(const cmatrix& inverse,
                                                  const stabilizer_options& options) {
  require_valid(inverse, options);
  switch (options.pairing) {
    case pairing_choice::given:
      return detail::stabilize_paired(inverse, identity_pairing(static_cast<int>(inverse.rows())),
                                      options, construct);
    case pairing_choice::explicit_sigma:
      return detail::stabilize_paired(inverse, options.explicit_pairing, options, construct);
    case pairing_choice::matched:
      return detail::stabilize_matched(inverse, options, construct);
  }
  throw precondition_error("pairing", "unknown pairing choice");
}

namespace {

// A real matrix but for imaginary parts at the level of rounding.
bool real_up_to_rounding(const cmatrix& m) {
  return m.imag().cwiseAbs().maxCoeff() <= 1e-12 * m.cwiseAbs().maxCoeff();
}

}  // namespace

bool searches_in_real_arithmetic(const transform& t, const stabilizer_options& options) {
  if (options.requested_field == field::complex_numbers) return false;
  if (t.is_real()) return true;
  return t.weights() && options.requested_field == field::automatic &&
         real_up_to_rounding(t.inverse() * t.weights()->asDiagonal());
}

stabilization<single_stabilizer> stabilize_single(const transform& t,
                                                  const stabilizer_options& options) {
  // Φ = W T with a real T: DΦ⁻¹ = D T⁻¹W⁻¹ is similar to (W⁻¹D) T⁻¹ (docs/mathematics.md §1),
  // so D = W D_T, with D_T the real stabilizer of T, has exactly the spectrum
  // of D_T T⁻¹ and is found on the (several times faster) real path.
  // With a pairing P the same holds: DPΦ⁻¹ = W D_T P T⁻¹ W⁻¹ is similar to
  // D_T P T⁻¹, and K_z = Φ⁻¹DP = T⁻¹ D_T P is the very gain of T; the
  // products Π|Φ⁻¹_{σ(k),k}| = Π|T⁻¹_{σ(k),k}| / Π|w_k| have the same
  // maximisers, so the matched pairing of T is that of Φ (docs/stabilizers.md).
  if (t.weights() && options.requested_field == field::automatic) {
    const cvector& w = *t.weights();
    const cmatrix unweighted_inverse = t.inverse() * w.asDiagonal();  // T⁻¹
    if (real_up_to_rounding(unweighted_inverse)) {
      auto real_result =
          stabilize_single(cmatrix(unweighted_inverse.real().cast<complex>()), options);
      if (auto* found = std::get_if<single_stabilizer>(&real_result)) {
        found->d = w.cwiseProduct(found->d);
        found->real = is_real(found->d);
        // from scratch, on Φ itself
        found->verified = verify_single(t.inverse(), found->d, found->pairing, options.stop);
        if (!found->verified.stable) {
          return no_stabilizer{failure_kind::not_found,
                               "the re-weighted D failed the independent eigenvalue check"};
        }
      }
      return real_result;
    }
  }
  return stabilize_single(t.inverse(), options);
}

}  // namespace formation::core
