// BFGS with a line search that never leaves the feasible set, for the design
// objectives (docs/stabilizers.md; Nocedal & Wright, Numerical Optimization,
// §6.1 and Alg. 3.1).
#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>

#include "objectives_detail.hpp"

namespace formation::core::detail {
namespace {

constexpr double armijo = 1e-4;
constexpr double gradient_tolerance = 1e-8;
constexpr double decrease_tolerance = 1e-12;
constexpr double max_step = 1.0;  // in the max-norm of the parameters
constexpr int max_halvings = 40;

struct line_step {
  rvector x;
  evaluation at;
};

// Backtracking from α = 1 along p (gᵀp < 0): the first feasible trial with
// f(x + αp) ≤ f(x) + 1e-4·α·gᵀp and f(x + αp) < f(x). With defer_gradient
// only the first trial, the one most often taken, comes with its gradient; a
// later one is evaluated again with it once it is taken (the same x, so the
// same value), since most of them are not.
std::optional<line_step> line_search(const objective_function& f, const rvector& x,
                                     const evaluation& at, const rvector& p, bool defer_gradient) {
  const double slope = at.gradient.dot(p);
  double alpha = 1.0;
  for (int k = 0; k < max_halvings; ++k, alpha *= 0.5) {
    rvector trial = x + alpha * p;
    const bool deferred = defer_gradient && k > 0;
    evaluation e = f(trial, !deferred);
    if (!(std::isfinite(e.value) && e.value < at.value &&
          e.value <= at.value + armijo * alpha * slope)) {
      continue;
    }
    if (deferred) {
      trial = x + alpha * p;
      e = f(trial, true);
      if (!std::isfinite(e.value)) continue;  // its gradient could not be had
    }
    return line_step{std::move(trial), std::move(e)};
  }
  return std::nullopt;
}

// H ← (I − ρ s yᵀ) H (I − ρ y sᵀ) + ρ s sᵀ, ρ = 1/(yᵀs); skipped unless the
// curvature yᵀs is positive. The first update starts from H = (yᵀs / yᵀy) I.
void update_inverse_hessian(rmatrix& h, bool& scaled, const rvector& s, const rvector& y) {
  const double ys = y.dot(s);
  if (!(ys > 1e-12 * s.norm() * y.norm())) return;
  if (!scaled) {
    h = rmatrix::Identity(s.size(), s.size()) * (ys / y.squaredNorm());
    scaled = true;
  }
  const double rho = 1.0 / ys;
  const rvector hy = h * y;
  // Expanded form of the product: H + ρ²(yᵀHy) s sᵀ + ρ s sᵀ − ρ(Hy sᵀ + s yᵀH).
  h += (rho * rho * y.dot(hy) + rho) * (s * s.transpose()) -
       rho * (hy * s.transpose() + s * hy.transpose());
}

}  // namespace

descent_result minimise_bfgs(const objective_function& f, rvector x0, evaluation start,
                             int max_iterations, const interrupt& stop, bool defer_gradient) {
  const Eigen::Index m = x0.size();
  descent_result out{std::move(x0), start.value, 0, "iteration cap"};
  evaluation at = std::move(start);
  rmatrix h = rmatrix::Identity(m, m);
  bool scaled = false;
  int small_decreases = 0;
  while (true) {
    stop.check("the gain optimisation");
    if (at.gradient.lpNorm<Eigen::Infinity>() <=
        gradient_tolerance * std::max(1.0, std::abs(at.value))) {
      out.stopped_because = "gradient below tolerance";
      break;
    }
    if (out.iterations >= max_iterations) {
      out.stopped_because = "iteration cap";
      break;
    }
    rvector p = -(h * at.gradient);
    if (!(at.gradient.dot(p) < 0.0)) p = -at.gradient;
    const double length = p.lpNorm<Eigen::Infinity>();
    if (length > max_step) p *= max_step / length;
    auto step = line_search(f, out.x, at, p, defer_gradient);
    if (!step && scaled) {
      // The quasi-Newton direction failed: restart from steepest descent.
      h = rmatrix::Identity(m, m);
      scaled = false;
      p = -at.gradient;
      const double g_length = p.lpNorm<Eigen::Infinity>();
      if (g_length > max_step) p *= max_step / g_length;
      step = line_search(f, out.x, at, p, defer_gradient);
    }
    if (!step) {
      out.stopped_because = "no decrease along the descent direction";
      break;
    }
    update_inverse_hessian(h, scaled, step->x - out.x, step->at.gradient - at.gradient);
    const double decrease = at.value - step->at.value;
    out.x = std::move(step->x);
    at = std::move(step->at);
    out.value = at.value;
    ++out.iterations;
    small_decreases = decrease <= decrease_tolerance * std::max(1.0, std::abs(at.value))
                          ? small_decreases + 1
                          : 0;
    if (small_decreases >= 2) {
      out.stopped_because = "relative decrease below tolerance";
      break;
    }
  }
  return out;
}

}  // namespace formation::core::detail
