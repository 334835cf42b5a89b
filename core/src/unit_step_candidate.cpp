#include "unit_step_candidate.hpp"

#include <array>
#include <cmath>
#include <limits>

#include "formation/core/spectrum.hpp"
#include "formation/core/transform_analysis.hpp"

namespace formation::core::detail {
namespace {

// Pivots s_k = det A_k / det A_{k−1} by elimination without row exchanges;
// nullopt when one is (numerically) zero.
std::optional<cvector> natural_pivots(cmatrix m, const interrupt& stop) {
  const Eigen::Index n = m.rows();
  const double tol = zero_pivot_tolerance(m.cwiseAbs().maxCoeff(), static_cast<int>(n));
  cvector pivots(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    stop.check_every(k, 16, "the unit-step stabilizer");
    pivots(k) = m(k, k);
    if (!(std::abs(pivots(k)) > tol)) return std::nullopt;
    const Eigen::Index rest = n - k - 1;
    if (rest == 0) break;
    m.block(k + 1, k + 1, rest, rest).noalias() -=
        (m.col(k).tail(rest) / pivots(k)) * m.row(k).tail(rest);
  }
  return pivots;
}

}  // namespace

std::optional<unit_step_d> unit_step_candidate(const cmatrix& a, const interrupt& stop) {
  const std::optional<cvector> pivots = natural_pivots(a, stop);
  if (!pivots) return std::nullopt;
  const Eigen::Index n = a.rows();
  cvector d(n);
  double smallest = std::numeric_limits<double>::infinity();
  for (Eigen::Index k = 0; k < n; ++k) {
    d(k) = std::conj((*pivots)(k)) / std::abs((*pivots)(k));
    if (k + 1 < n) smallest = std::min(smallest, std::abs((*pivots)(k)));
  }
  if (n == 1) return unit_step_d{d, (d(0) * a(0, 0)).real()};
  const complex last_direction = std::conj((*pivots)(n - 1)) / std::norm((*pivots)(n - 1));
  std::optional<unit_step_d> best;
  double best_margin = 0.0;
  // The new eigenvalue sits near c times the smallest pivot: for the
  // last-agent-first Jacobi chain ρ peaks near c = 0.1 (docs/performance.md,
  // "Large Jacobi transforms").
  for (const double c : std::array{0.3, 0.1, 0.03, 0.01}) {
    stop.check("the unit-step stabilizer");
    d(n - 1) = c * smallest * last_direction;
    const cvector lambda = eigenvalues(cmatrix(d.asDiagonal() * a));
    const double rho = eigenvalue_ratio(lambda);
    if (lambda.real().minCoeff() > stability_threshold(lambda) && rho > best_margin) {
      best_margin = rho;
      best = unit_step_d{d, lambda.real().minCoeff()};
    } else if (best) {
      break;  // past the peak
    }
  }
  return best;
}

}  // namespace formation::core::detail
