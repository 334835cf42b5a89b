#include "pairing_search.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <set>
#include <string>
#include <utility>

#include "formation/core/lyapunov.hpp"
#include "formation/core/pairing.hpp"
#include "formation/core/spectrum.hpp"

namespace formation::core {
namespace {

constexpr double infinity = std::numeric_limits<double>::infinity();
// A swap is kept only when it lowers the score by this fraction: ties
// within rounding do not move σ away from the matched optimum.
constexpr double swap_gain = 0.01;

std::string describe(const std::vector<int>& sigma) {
  std::string out = "(";
  for (std::size_t k = 0; k < sigma.size(); ++k) {
    out += (k ? ", " : "") + std::to_string(sigma[k]);
  }
  return out + ")";
}

// pairing_score with min Re λ already known (eig(K_z) = eig(D·PA)).
double score_with_rate(const cmatrix& inverse, const cvector& d, const std::vector<int>& sigma,
                       double min_real_part) {
  if (!(min_real_part > 0.0)) return infinity;
  const lyapunov_certificate c = certify_right_half_plane(paired_gain(inverse, d, sigma));
  // P of K/c is c·P: ‖P‖_F · min Re λ is the norm at the common rate 1.
  return std::isfinite(c.p_norm) && c.p_norm > 0.0 ? c.p_norm * min_real_part : infinity;
}

struct candidate {
  single_stabilizer found;
  double score = infinity;
};

candidate scored(const cmatrix& inverse, single_stabilizer found,
                 const stabilizer_options& options) {
  options.stop.check("the pairing's score");
  const double score =
      score_with_rate(inverse, found.d, found.pairing, found.verified.min_real_part);
  return candidate{std::move(found), score};
}

std::optional<candidate> try_pairing(const cmatrix& inverse, const std::vector<int>& sigma,
                                     const stabilizer_options& options,
                                     detail::construction build) {
  auto result = detail::stabilize_paired(inverse, sigma, options, build);
  auto* found = std::get_if<single_stabilizer>(&result);
  if (!found) return std::nullopt;
  return scored(inverse, std::move(*found), options);
}

// The swaps (k, l) of σ whose diagonal entries stay nonzero, by the loss
// log|A_{σk,k}| + log|A_{σl,l}| − log|A_{σl,k}| − log|A_{σk,l}| of the log
// product, smallest first: the swaps that keep the pairing nearly matched.
// Entries at rounding level, |a| ≤ n ε max|A| (the zeros of a computed
// inverse), count as zero.
std::vector<std::pair<int, int>> ranked_swaps(const cmatrix& a, const std::vector<int>& sigma) {
  const int n = static_cast<int>(sigma.size());
  const double zero = n * std::numeric_limits<double>::epsilon() * a.cwiseAbs().maxCoeff();
  auto entry = [&](int agent, int coordinate) {
    const double m = std::abs(a(agent, coordinate));
    return m > zero ? m : 0.0;
  };
  std::vector<std::pair<double, std::pair<int, int>>> ranked;
  for (int k = 0; k < n; ++k) {
    for (int l = k + 1; l < n; ++l) {
      const int sk = sigma[static_cast<std::size_t>(k)], sl = sigma[static_cast<std::size_t>(l)];
      const double new_k = entry(sl, k), new_l = entry(sk, l);
      if (new_k == 0.0 || new_l == 0.0) continue;
      const double loss =
          std::log(entry(sk, k)) + std::log(entry(sl, l)) - std::log(new_k) - std::log(new_l);
      ranked.push_back({loss, {k, l}});
    }
  }
  std::sort(ranked.begin(), ranked.end());
  std::vector<std::pair<int, int>> out;
  out.reserve(ranked.size());
  for (const auto& r : ranked) out.push_back(r.second);
  return out;
}

// First-improvement local search: up to min(n, max_pairing_swaps) swaps
// tried (n ≤ swap_search_up_to), the cheapest-looking first, none of the
// pairings in `tried` again; a swap is kept when it lowers the score by
// swap_gain, and the ranking restarts from the new σ.
void improve_by_swaps(const cmatrix& inverse, const stabilizer_options& options,
                      detail::construction build, std::set<std::vector<int>> tried,
                      candidate& best) {
  const int n = static_cast<int>(inverse.rows());
  if (n > swap_search_up_to) return;
  int budget = std::min(n, options.max_pairing_swaps);
  bool improved = true;
  while (budget > 0 && improved) {
    improved = false;
    for (const auto& [k, l] : ranked_swaps(inverse, best.found.pairing)) {
      if (budget == 0) break;
      std::vector<int> sigma = best.found.pairing;
      std::swap(sigma[static_cast<std::size_t>(k)], sigma[static_cast<std::size_t>(l)]);
      if (!tried.insert(sigma).second) continue;
      --budget;
      auto next = try_pairing(inverse, sigma, options, build);
      if (next && next->score < (1.0 - swap_gain) * best.score) {
        best = std::move(*next);
        improved = true;
        break;
      }
    }
  }
}

}  // namespace

double pairing_score(const cmatrix& inverse, const cvector& d, const std::vector<int>& pairing) {
  const cmatrix k_z = paired_gain(inverse, d, pairing);
  return score_with_rate(inverse, d, pairing, eigenvalues(k_z).real().minCoeff());
}

namespace detail {

stabilization<single_stabilizer> stabilize_paired(const cmatrix& inverse,
                                                  const std::vector<int>& sigma,
                                                  const stabilizer_options& options,
                                                  construction build) {
  if (is_identity(sigma)) {
    auto result = build(inverse, options);
    if (auto* found = std::get_if<single_stabilizer>(&result)) found->pairing = sigma;
    return result;
  }
  auto result = build(permuted_rows(inverse, sigma), options);
  if (auto* failure = std::get_if<no_stabilizer>(&result)) {
    failure->reason = "with the pairing sigma = " + describe(sigma) +
                      " (coordinate k driven by agent sigma[k], so P*inverse(Phi), row k = row "
                      "sigma[k] of inverse(Phi), takes the place of inverse(Phi)): " +
                      failure->reason;
    return result;
  }
  auto& found = std::get<single_stabilizer>(result);
  found.pairing = sigma;
  // from scratch, on A itself
  found.verified = verify_single(inverse, found.d, sigma, options.stop);
  if (!found.verified.stable) {
    return no_stabilizer{failure_kind::not_found, "the D found for the pairing " + describe(sigma) +
                                                      " failed the independent eigenvalue check"};
  }
  return result;
}

stabilization<single_stabilizer> stabilize_matched(const cmatrix& inverse,
                                                   const stabilizer_options& options,
                                                   construction build) {
  const pairing_matches matches = matched_pairing(inverse, matched_pairing_ties, options.stop);
  const int n = static_cast<int>(inverse.rows());
  if (!matches.found()) {
    // det A = 0 exactly: the construction's own check says so when A is
    // also numerically singular, the matching's reason otherwise.
    auto result = build(inverse, options);
    if (auto* failure = std::get_if<no_stabilizer>(&result)) return *failure;
    return no_stabilizer{failure_kind::proved_impossible, matches.reason};
  }
  // The given pairing competes too: a maximum product does not always
  // give the better-conditioned loop, and so the result is never worse
  // than the given pairing's by the score.
  std::vector<std::vector<int>> candidates = matches.optima;
  if (std::find(candidates.begin(), candidates.end(), identity_pairing(n)) == candidates.end()) {
    candidates.push_back(identity_pairing(n));
  }
  // Above swap_search_up_to each construction costs O(n³) to O(n⁴): the
  // candidates are then tried in order only until one is found.
  const bool first_found_wins = n > swap_search_up_to;
  std::optional<candidate> best;
  std::string first_reason;
  for (const auto& sigma : candidates) {
    auto result = stabilize_paired(inverse, sigma, options, build);
    if (auto* failure = std::get_if<no_stabilizer>(&result)) {
      if (first_reason.empty()) first_reason = failure->reason;
      continue;
    }
    auto next = scored(inverse, std::get<single_stabilizer>(std::move(result)), options);
    if (!best || next.score < best->score) best = std::move(next);
    if (first_found_wins) break;
  }
  if (!best) {
    return no_stabilizer{failure_kind::not_found,
                         "no D was found for the matched pairing " +
                             describe(matches.optima.front()) +
                             ", its ties or the given pairing: " + first_reason};
  }
  improve_by_swaps(inverse, options, build, {candidates.begin(), candidates.end()}, *best);
  return std::move(best->found);
}

}  // namespace detail
}  // namespace formation::core
