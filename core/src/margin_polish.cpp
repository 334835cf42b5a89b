#include "margin_polish.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "eigen_kernels.hpp"
#include "formation/core/spectrum.hpp"

namespace formation::core::detail {
namespace {

// Minimum-norm point of the convex hull of the columns of g, by Frank–Wolfe
// with exact line search on the simplex (the hull has a handful of points).
rvector min_norm_combination(const rmatrix& g) {
  const Eigen::Index m = g.cols();
  const rmatrix gram = g.transpose() * g;
  rvector w = rvector::Constant(m, 1.0 / static_cast<double>(m));
  for (int it = 0; it < 100 && m > 1; ++it) {
    const rvector grad = gram * w;
    Eigen::Index vertex = 0;
    grad.minCoeff(&vertex);
    rvector direction = -w;
    direction(vertex) += 1.0;
    const double curvature = direction.dot(gram * direction);
    if (!(curvature > 0.0)) break;
    const double step = std::clamp(-grad.dot(direction) / curvature, 0.0, 1.0);
    if (step <= 1e-12) break;
    w += step * direction;
  }
  return g * w;
}

// Ascent of log ρ = log min Re λ − log max |λ| over u = log|d| (and φ = arg d
// when complex). ρ is not smooth where several eigenvalues are active, so
// each step takes the steepest-ascent direction of the nonsmooth function:
// the minimum-norm point of the convex hull of the gradients
//   ∇ log Re λ_i − ∇ log |λ_j|
// over the eigenvalues i near the minimum real part and j near the maximum
// modulus (gradient sampling with an active set). The eigenvalue gradients
// come from first-order perturbation: ∂λ_i/∂u_j = λ_i (y_i)_j (x_i)_j with
// x_i, y_i the right and left eigenvectors of the scaled matrix
// B = S⁻¹ D A S (S = |D|^½, docs/stabilizers.md §9; ∂B/∂u_j = e_j e_jᵀ B),
// y_i x_i = 1, and ∂λ_i/∂φ_j = i ∂λ_i/∂u_j. Every solve is of B, whose
// eigenvalues are those of D A with the accuracy of the scaled form. A step
// is kept only when ρ recomputed from scratch improves.
template <class Scalar>
cvector polish(const cmatrix& inverse_in, const cvector& d_in, const polish_options& options) {
  using k = kernels<Scalar>;
  const typename k::matrix a = k::from(inverse_in);
  const Eigen::Index n = a.rows();
  const Eigen::Index dims = options.phases ? 2 * n : n;
  cvector d = d_in;
  auto scaled = [&](const cvector& dd) {
    options.stop.check("the margin polish");
    rvector root;
    typename k::vector signed_root;
    split_scaling(k::from(dd), root, signed_root);
    return typename k::matrix(signed_root.asDiagonal() * a * root.asDiagonal());
  };
  auto margin_of = [&](const cvector& dd) { return eigenvalue_ratio(k::eigenvalues(scaled(dd))); };
  // λ and X of the current d. The first trial of each step is decomposed
  // in full, so that when it is kept (as it mostly is) the next step starts
  // from its decomposition; the eigenvalues are those of the eigenvalue-only
  // solve, bit for bit (the same Schur form).
  cvector lambda;
  cmatrix x;
  auto decompose = [&](const cvector& dd, cvector& values, cmatrix& vectors) {
    k::eigen_decomposition(scaled(dd), values, vectors);
    return eigenvalue_ratio(values);
  };
  double best = decompose(d, lambda, x);
  bool decomposed = true;  // λ and X are of d
  double step = 0.05;
  double active = 0.05;  // relative width of the active sets
  int failures = 0;      // consecutive iterations without a better ρ
  for (int it = 0; it < options.max_iterations && active > 1e-6 && failures < options.max_failures;
       ++it) {
    options.stop.check("the margin polish");
    if (!decomposed) decompose(d, lambda, x);
    decomposed = true;
    const cmatrix y = left_eigenvectors(x);
    if (!y.allFinite()) break;  // defective spectrum: no reliable gradient
    const cmatrix g = y.transpose().cwiseProduct(x) * lambda.asDiagonal();  // g(j, i) = ∂λ_i/∂u_j
    const double low = lambda.real().minCoeff();
    const double high = lambda.cwiseAbs().maxCoeff();
    if (!(low > 0.0)) break;

    auto gradient = [&](Eigen::Index i, bool of_modulus) {
      rvector out(dims);
      // ∂ log Re λ = Re ∂λ / Re λ ;  ∂ log|λ| = Re(conj λ ∂λ) / |λ|²
      const complex weight = of_modulus ? std::conj(lambda(i)) / std::norm(lambda(i))
                                        : complex(1.0 / lambda(i).real());
      out.head(n) = (g.col(i) * weight).real();
      if (options.phases) out.tail(n) = (g.col(i) * (weight * complex(0.0, 1.0))).real();
      return out;
    };
    std::vector<Eigen::Index> lows, highs;
    for (Eigen::Index i = 0; i < lambda.size(); ++i) {
      if (lambda(i).real() <= low * (1.0 + active)) lows.push_back(i);
      if (std::abs(lambda(i)) >= high * (1.0 - active)) highs.push_back(i);
    }
    constexpr std::size_t cap = 6;  // keep the hull small: the most active ones
    std::sort(lows.begin(), lows.end(),
              [&](auto p, auto q) { return lambda(p).real() < lambda(q).real(); });
    std::sort(highs.begin(), highs.end(),
              [&](auto p, auto q) { return std::abs(lambda(p)) > std::abs(lambda(q)); });
    lows.resize(std::min(lows.size(), cap));
    highs.resize(std::min(highs.size(), cap));
    rmatrix hull(dims, static_cast<Eigen::Index>(lows.size() * highs.size()));
    Eigen::Index column = 0;
    for (const auto i : lows) {
      const rvector up = gradient(i, false);
      for (const auto j : highs) hull.col(column++) = up - gradient(j, true);
    }
    const rvector direction = min_norm_combination(hull);
    const double norm = direction.norm();
    if (!(norm > 1e-12) || !std::isfinite(norm)) {
      active *= 0.25;  // stationary for this active set: look closer
      ++failures;
      continue;
    }
    bool improved = false;
    for (int tries = 0; tries < 6; ++tries) {
      cvector trial(n);
      for (Eigen::Index j = 0; j < n; ++j) {
        const double phase = options.phases ? direction(n + j) : 0.0;
        trial(j) = d(j) * std::exp(complex(direction(j), phase) * (step / norm));
      }
      cvector trial_lambda;
      cmatrix trial_x;
      const double candidate =
          tries == 0 ? decompose(trial, trial_lambda, trial_x) : margin_of(trial);
      if (candidate > best) {
        best = candidate;
        d = trial;
        decomposed = tries == 0;
        if (decomposed) {
          lambda = std::move(trial_lambda);
          x = std::move(trial_x);
        }
        step *= 2.0;
        improved = true;
        break;
      }
      step *= 0.3;
    }
    failures = improved ? 0 : failures + 1;
    if (!improved) {
      active *= 0.25;
      step = std::max(step, 1e-3);
    }
  }
  return d;
}

}  // namespace

cvector polish_margin(const cmatrix& inverse, const cvector& d, const polish_options& options) {
  if (!options.phases && is_real(inverse) && is_real(d)) {
    return polish<double>(inverse, d, options);
  }
  return polish<complex>(inverse, d, options);
}

}  // namespace formation::core::detail
