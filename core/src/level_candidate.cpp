#include "level_candidate.hpp"

#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <numeric>

#include "formation/core/spectrum.hpp"
#include "sparsity_pattern.hpp"

namespace formation::core::detail {
namespace {

// True when the graph with an edge i → j for every nonzero m_ij has a cycle
// through `candidate` and the positions in `chosen` (depth-first search
// from the candidate's successors back to it).
bool closes_cycle(const pattern& nonzero, Eigen::Index candidate,
                  const std::vector<Eigen::Index>& chosen) {
  std::vector<char> seen(chosen.size(), 0);
  std::vector<std::size_t> stack;
  for (std::size_t p = 0; p < chosen.size(); ++p) {
    if (nonzero(candidate, chosen[p])) {
      seen[p] = 1;
      stack.push_back(p);
    }
  }
  while (!stack.empty()) {
    const Eigen::Index v = chosen[stack.back()];
    stack.pop_back();
    if (nonzero(v, candidate)) return true;
    for (std::size_t p = 0; p < chosen.size(); ++p) {
      if (seen[p] == 0 && nonzero(v, chosen[p])) {
        seen[p] = 1;
        stack.push_back(p);
      }
    }
  }
  return false;
}

// A maximal set of positions, taken in order, on which m is triangular up
// to a symmetric permutation (its graph has no cycle) with a nonzero
// diagonal: the eigenvalues of m there are its diagonal entries.
std::vector<Eigen::Index> triangular_subset(const cmatrix& m) {
  const pattern nonzero = nonzero_pattern(m);
  std::vector<Eigen::Index> chosen;
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    if (nonzero(i, i) && !closes_cycle(nonzero, i, chosen)) chosen.push_back(i);
  }
  return chosen;
}

}  // namespace

std::vector<level> triangular_levels(const cmatrix& a, const interrupt& stop) {
  std::vector<level> levels;
  cmatrix m = a;  // the Schur complement of A over the levels so far
  std::vector<int> rest(static_cast<std::size_t>(a.rows()));
  std::iota(rest.begin(), rest.end(), 0);
  while (!rest.empty()) {
    stop.check("the level stabilizer");
    if (levels.size() == static_cast<std::size_t>(max_levels)) return {};
    const std::vector<Eigen::Index> chosen = triangular_subset(m);
    if (chosen.empty()) return {};
    level next;
    next.pivots.resize(static_cast<Eigen::Index>(chosen.size()));
    std::vector<char> in_level(static_cast<std::size_t>(m.rows()), 0);
    for (std::size_t p = 0; p < chosen.size(); ++p) {
      const Eigen::Index i = chosen[p];
      next.indices.push_back(rest[static_cast<std::size_t>(i)]);
      next.pivots(static_cast<Eigen::Index>(p)) = m(i, i);
      in_level[static_cast<std::size_t>(i)] = 1;
    }
    levels.push_back(std::move(next));
    std::vector<Eigen::Index> others;
    std::vector<int> remaining;
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
      if (in_level[static_cast<std::size_t>(i)] != 0) continue;
      others.push_back(i);
      remaining.push_back(rest[static_cast<std::size_t>(i)]);
    }
    if (others.empty()) break;
    const cmatrix coupling = m(chosen, chosen).partialPivLu().solve(cmatrix(m(chosen, others)));
    m = cmatrix(m(others, others)) - cmatrix(m(others, chosen)) * coupling;
    rest = std::move(remaining);
  }
  return levels;
}

std::optional<level_d> level_candidate(const cmatrix& a, const interrupt& stop) {
  const std::vector<level> levels = triangular_levels(a, stop);
  if (levels.empty()) return std::nullopt;
  // Level ℓ (from 0) gets d_i = c^ℓ / pivot_i.
  auto diagonal = [&](double c) {
    cvector d(a.rows());
    double scale = 1.0;
    for (const level& lv : levels) {
      for (std::size_t p = 0; p < lv.indices.size(); ++p) {
        d(lv.indices[p]) = scale / lv.pivots(static_cast<Eigen::Index>(p));
      }
      scale *= c;
    }
    return d;
  };
  std::optional<level_d> best;
  double best_log_c = 0.0;
  // Returns ρ of the trial at c = 10^log_c (−∞ when unstable) and keeps the best.
  auto trial = [&](double log_c) {
    stop.check("the level stabilizer");
    const cvector d = diagonal(std::pow(10.0, log_c));
    // The levels' d spans decades: the scaled solve keeps the slow level's
    // eigenvalues (docs/stabilizers.md §9).
    const cvector lambda = eigenvalues_of_scaled_rows(d, a);
    if (!(lambda.real().minCoeff() > stability_threshold(lambda))) {
      return -std::numeric_limits<double>::infinity();
    }
    const double rho = eigenvalue_ratio(lambda);
    if (rho > (best ? best->ratio : 0.0)) {
      best_log_c = log_c;
      best = level_d{d, {}, static_cast<int>(levels.size()), lambda.real().minCoeff(), rho};
    }
    return rho;
  };
  if (levels.size() == 1) {
    trial(0.0);
  } else {
    // c = 10^(−k/4) downwards, until ρ has fallen twice in a row past the
    // best stable trial (ρ rises as the time scales separate, then falls as
    // the slowest level slows down), then halved steps around the best.
    int falls = 0;
    double previous = -std::numeric_limits<double>::infinity();
    for (int k = 0; k <= 16 && falls < 2; ++k) {
      const double rho = trial(-0.25 * k);
      falls = best && rho < previous ? falls + 1 : 0;
      previous = rho;
    }
    for (const double step : {0.125, 0.0625}) {
      if (!best) break;
      const double centre = best_log_c;
      trial(centre + step);
      trial(centre - step);
    }
  }
  if (!best) return std::nullopt;
  for (const level& lv : levels) {
    best->ordering.insert(best->ordering.end(), lv.indices.begin(), lv.indices.end());
  }
  return best;
}

}  // namespace formation::core::detail
