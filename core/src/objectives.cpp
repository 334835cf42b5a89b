// Design objectives for a diagonal stabilizer (objectives.hpp, docs/stabilizers.md):
// preconditions, the parametrisation of d and the two minimisations.
#include "formation/core/objectives.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "chain_start.hpp"
#include "formation/core/error.hpp"
#include "formation/core/pairing.hpp"
#include "objectives_detail.hpp"

namespace formation::core {
namespace {

constexpr double infinity = std::numeric_limits<double>::infinity();
// Scaling up to a rate overshoots it by this much, so that rounding in the
// eigenvalues of the scaled K cannot leave it just below.
constexpr double rate_margin = 1e-10;

void require_pairing(const std::vector<int>& pairing, Eigen::Index n) {
  if (pairing.empty()) return;
  if (static_cast<Eigen::Index>(pairing.size()) != n) {
    throw precondition_error("pairing", "pairing must have " + std::to_string(n) +
                                            " entries, got " + std::to_string(pairing.size()));
  }
  std::vector<bool> seen(pairing.size(), false);
  for (std::size_t k = 0; k < pairing.size(); ++k) {
    const int j = pairing[k];
    if (j < 0 || j >= static_cast<int>(n) || seen[static_cast<std::size_t>(j)]) {
      throw precondition_error("pairing/" + std::to_string(k),
                               "pairing must be a permutation of 0.." + std::to_string(n - 1) +
                                   "; entry " + std::to_string(k) + " is " + std::to_string(j));
    }
    seen[static_cast<std::size_t>(j)] = true;
  }
}

void require_loop(const cmatrix& inverse, const cvector& d, const std::vector<int>& pairing) {
  require_square(inverse, "inverse");
  require_finite(inverse, "inverse");
  if (d.size() != inverse.rows()) {
    throw precondition_error("d", "d must have " + std::to_string(inverse.rows()) +
                                      " entries, got " + std::to_string(d.size()));
  }
  require_finite(d, "d");
  require_pairing(pairing, inverse.rows());
}

void require_effort_weight(double r) {
  if (!(std::isfinite(r) && r > 0.0)) {
    throw precondition_error("effort_weight", "effort_weight must be finite and > 0");
  }
}

void require_power(double p) {
  if (!(std::isfinite(p) && p >= 1.0)) {
    throw precondition_error("transient_power", "transient_power must be finite and ≥ 1");
  }
}

void require_options(const objective_options& options) {
  require_effort_weight(options.effort_weight);
  require_power(options.transient_power);
  if (options.rate && !(std::isfinite(*options.rate) && *options.rate > 0.0)) {
    throw precondition_error("rate", "rate must be finite and > 0");
  }
  if (options.max_iterations < 0) {
    throw precondition_error("max_iterations", "max_iterations must be ≥ 0");
  }
}

[[noreturn]] void not_stabilizing() {
  throw precondition_error("d", "d₀ does not stabilize K = Φ⁻¹·D·P (min Re λ(K) ≤ 0)");
}

// x = (u, φ): d_j = e^{u_j + iφ_j}, or d_j = sign_j·e^{u_j} when A and d₀ are
// real (the signs are kept: a real d cannot change sign without passing 0).
// With δd_j = d_j (δu_j + i δφ_j) and dJ = 2 Re Σ slope_j δd_j:
//   ∂J/∂u_j = 2 Re(slope_j d_j),  ∂J/∂φ_j = −2 Im(slope_j d_j).
class gain_parameters {
 public:
  gain_parameters(const cvector& d0, bool phases)
      : n_(d0.size()), phases_(phases), sign_(d0.real().array().sign()) {}

  [[nodiscard]] rvector of(const cvector& d) const {
    rvector x(phases_ ? 2 * n_ : n_);
    x.head(n_) = d.array().abs().log();
    if (phases_) x.tail(n_) = d.array().arg();
    return x;
  }
  [[nodiscard]] cvector gain(const rvector& x) const {
    cvector d(n_);
    for (Eigen::Index j = 0; j < n_; ++j) {
      d(j) = phases_ ? std::polar(std::exp(x(j)), x(n_ + j)) : complex(sign_(j) * std::exp(x(j)));
    }
    return d;
  }
  [[nodiscard]] rvector gradient(const cvector& d, const cvector& slope) const {
    rvector g(phases_ ? 2 * n_ : n_);
    const cvector product = slope.cwiseProduct(d);
    g.head(n_) = 2.0 * product.real();
    if (phases_) g.tail(n_) = -2.0 * product.imag();
    return g;
  }
  // Scaling d by c > 0 adds log c to every u_j.
  static void scale(rvector& x, Eigen::Index n, double c) { x.head(n).array() += std::log(c); }
  [[nodiscard]] Eigen::Index size() const noexcept { return n_; }

 private:
  Eigen::Index n_;
  bool phases_;
  rvector sign_;
};

bool needs_phases(const cmatrix& inverse, const cvector& d0) {
  return !is_real(inverse) || !is_real(d0);
}

}  // namespace

double lq_cost(const cmatrix& inverse, const cvector& d, const std::vector<int>& pairing,
               double effort_weight) {
  require_loop(inverse, d, pairing);
  require_effort_weight(effort_weight);
  return detail::lq_value(inverse, d, pairing, effort_weight, false).value;
}

double transient_surrogate(const cmatrix& inverse, const cvector& d,
                           const std::vector<int>& pairing, double power) {
  require_loop(inverse, d, pairing);
  require_power(power);
  return detail::transient_value(inverse, d, pairing, power, false).value;
}

objective_slope lq_cost_slope(const cmatrix& inverse, const cvector& d,
                              const std::vector<int>& pairing, double effort_weight) {
  require_loop(inverse, d, pairing);
  require_effort_weight(effort_weight);
  auto v = detail::lq_value(inverse, d, pairing, effort_weight, true);
  return {v.value, std::move(v.slope)};
}

detail::peak_window grid_for(const cmatrix& inverse, const cvector& d,
                             const std::vector<int>& pairing, const cvector& grid_of) {
  if (grid_of.size() == 0) return detail::window_of(inverse, d, pairing);
  require_loop(inverse, grid_of, pairing);
  return detail::window_of(inverse, grid_of, pairing);
}

double sampled_peak(const cmatrix& inverse, const cvector& d, const std::vector<int>& pairing,
                    const cvector& grid_of) {
  require_loop(inverse, d, pairing);
  return detail::sampled_peak_value(inverse, d, pairing, grid_for(inverse, d, pairing, grid_of),
                                    false)
      .value;
}

objective_slope sampled_peak_slope(const cmatrix& inverse, const cvector& d,
                                   const std::vector<int>& pairing, const cvector& grid_of) {
  require_loop(inverse, d, pairing);
  auto v =
      detail::sampled_peak_value(inverse, d, pairing, grid_for(inverse, d, pairing, grid_of), true);
  return {v.value, std::move(v.slope)};
}

objective_slope transient_surrogate_slope(const cmatrix& inverse, const cvector& d,
                                          const std::vector<int>& pairing, double power) {
  require_loop(inverse, d, pairing);
  require_power(power);
  auto v = detail::transient_value(inverse, d, pairing, power, true);
  return {v.value, std::move(v.slope)};
}

scaling best_scaling(const cmatrix& inverse, const cvector& d, const std::vector<int>& pairing,
                     double effort_weight, std::optional<double> rate) {
  require_loop(inverse, d, pairing);
  require_effort_weight(effort_weight);
  if (rate && !(std::isfinite(*rate) && *rate > 0.0)) {
    throw precondition_error("rate", "rate must be finite and > 0");
  }
  const scaling none{1.0, infinity};
  const detail::gain_schur s = detail::schur_of_gain(detail::paired_gain(inverse, d, pairing));
  if (!(s.decay_rate > 0.0)) return none;
  const Eigen::Index n = inverse.rows();
  // a = tr X, Tᴴ X̃ + X̃ T = I; b = tr Y, Tᴴ Ỹ + Ỹ T = TᴴT (Uᴴ KᴴK U = TᴴT).
  const auto x = detail::solve_schur_lyapunov(s, cmatrix::Identity(n, n));
  const auto y = detail::solve_schur_lyapunov(s, s.t.adjoint() * s.t);
  if (!x || !y) return none;
  const double a = x->trace().real();
  const double b = y->trace().real();
  if (!(std::isfinite(a) && std::isfinite(b) && a > 0.0 && b > 0.0)) return none;
  double c = std::sqrt(a / (effort_weight * b));
  if (rate) c = std::max(c, *rate / s.decay_rate * (1.0 + rate_margin));
  return {c, a / c + effort_weight * b * c};
}

namespace {

struct lq_descent {
  cvector d;
  double scaled_value = 0.0;  // J at the best scaling of the start
  detail::descent_result descent;
};

// BFGS on J from the best scaling of `start` (minimise_lq), over the
// parameters of `phases` (signs of a real start kept); nullopt when J is not
// finite there (a start whose P is not numerically positive definite).
std::optional<lq_descent> descend_lq(const cmatrix& inverse, const cvector& start,
                                     const std::vector<int>& pairing,
                                     const objective_options& options, bool phases) {
  const double r = options.effort_weight;
  const Eigen::Index n = start.size();
  const gain_parameters parameters(start, phases);
  const std::optional<double> rate = options.rate;
  // Evaluates J at x; with a rate, first scales d up by rate/decay_rate(K)
  // when K is too slow (J need not decrease: the line search decides).
  const detail::objective_function f = [&](rvector& x, bool with_gradient) -> detail::evaluation {
    cvector d = parameters.gain(x);
    detail::loop_value v = detail::lq_value(inverse, d, pairing, r, with_gradient);
    bool scaled = false;
    // Rounding in the eigenvalues of the scaled K may leave it a hair below
    // the rate: scale again (a few times at most).
    for (int k = 0; k < 3 && rate && std::isfinite(v.value) && v.decay_rate < *rate; ++k) {
      gain_parameters::scale(x, n, *rate / v.decay_rate * (1.0 + rate_margin));
      d = parameters.gain(x);
      v = detail::lq_value(inverse, d, pairing, r, with_gradient);
      scaled = true;
    }
    if (!std::isfinite(v.value) || (rate && v.decay_rate < *rate)) return {infinity, rvector()};
    if (!with_gradient) return {v.value, rvector()};
    rvector gradient = parameters.gradient(d, v.slope);
    if (scaled && v.decay_slope.size() == n) {
      // On the rate the descent sees g(x) = J(x + s(x)·1), s = log(rate/decay_rate):
      // ∇g = ∇J − (1ᵀ∇_u J)·∇decay_rate/decay_rate.
      const double along_scale = gradient.head(n).sum();
      gradient -= along_scale / v.decay_rate * parameters.gradient(d, v.decay_slope);
    }
    return {v.value, std::move(gradient)};
  };
  const scaling best = best_scaling(inverse, start, pairing, r, rate);
  rvector x = parameters.of(start);
  gain_parameters::scale(x, n, best.c);
  detail::evaluation at = f(x, true);
  if (!std::isfinite(at.value)) return std::nullopt;
  const double scaled_value = at.value;
  // The gradient's two Lyapunov solves and products cost about as much as J.
  detail::descent_result descent = detail::minimise_bfgs(
      f, std::move(x), std::move(at), options.max_iterations, options.stop, true);
  return lq_descent{parameters.gain(descent.x), scaled_value, std::move(descent)};
}

}  // namespace

optimised_gain minimise_lq(const cmatrix& inverse, const cvector& d0,
                           const std::vector<int>& pairing, const objective_options& options) {
  require_loop(inverse, d0, pairing);
  require_options(options);
  const detail::loop_value start =
      detail::lq_value(inverse, d0, pairing, options.effort_weight, false);
  if (!std::isfinite(start.value)) not_stabilizing();
  const bool phases = needs_phases(inverse, d0);
  std::optional<lq_descent> from_d0 = descend_lq(inverse, d0, pairing, options, phases);
  if (!from_d0) not_stabilizing();  // c·d₀ is as stable as d₀
  optimised_gain out{std::move(from_d0->d),
                     start.value,
                     from_d0->scaled_value,
                     from_d0->descent.value,
                     from_d0->descent.iterations,
                     from_d0->descent.stopped_because,
                     std::nullopt};
  // The chain start is built on P·A (row k is row σ(k) of A): eig(A·D·P) = eig(D·P·A).
  const std::optional<cvector> chain =
      options.chain_start
          ? detail::chain_start(pairing.empty() ? inverse : permuted_rows(inverse, pairing),
                                options.stop)
          : std::nullopt;
  std::optional<lq_descent> from_chain =
      chain ? descend_lq(inverse, *chain, pairing, options, phases) : std::nullopt;
  if (from_chain) {
    out.chain = chain_descent{from_chain->scaled_value, from_chain->descent.value,
                              from_chain->descent.iterations,
                              std::move(from_chain->descent.stopped_because), false};
    if (from_chain->descent.value < out.objective) {
      out.chain->chosen = true;
      out.d = std::move(from_chain->d);
      out.objective = from_chain->descent.value;
    }
  }
  // The descents only accept decreases; this guards the promise against rounding.
  const std::optional<double> rate = options.rate;
  if (!rate || start.decay_rate >= *rate) {
    if (out.objective > out.objective_start) {
      out.d = d0;
      out.objective = out.objective_start;
      if (out.chain) out.chain->chosen = false;
    }
  }
  return out;
}

optimised_gain minimise_transient(const cmatrix& inverse, const cvector& d0,
                                  const std::vector<int>& pairing,
                                  const objective_options& options) {
  require_loop(inverse, d0, pairing);
  require_options(options);
  const double p = options.transient_power;
  const bool sampled = options.measure == transient_measure::sampled_peak;
  const detail::peak_window window = detail::window_of(inverse, d0, pairing);
  const auto measure = [&](const cvector& d, bool with_slope) {
    return sampled ? detail::sampled_peak_value(inverse, d, pairing, window, with_slope)
                   : detail::transient_value(inverse, d, pairing, p, with_slope);
  };
  const detail::loop_value start = measure(d0, false);
  if (!std::isfinite(start.value)) not_stabilizing();
  const gain_parameters parameters(d0, needs_phases(inverse, d0));
  const detail::objective_function f = [&](rvector& x, bool with_gradient) -> detail::evaluation {
    const cvector d = parameters.gain(x);
    const detail::loop_value v = measure(d, with_gradient);  // unchanged by the scale of d
    if (!std::isfinite(v.value)) return {infinity, rvector()};
    if (!with_gradient) return {v.value, rvector()};
    return {v.value, parameters.gradient(d, v.slope)};
  };
  rvector x = parameters.of(d0);
  detail::evaluation at = f(x, true);
  if (!std::isfinite(at.value)) not_stabilizing();
  // The value's exponentials are most of an evaluation: every trial takes
  // its gradient along.
  const detail::descent_result descent = detail::minimise_bfgs(
      f, std::move(x), std::move(at), options.max_iterations, options.stop, false);
  // The measure is scale-free: scale to the rate, or back to the start's decay rate.
  cvector d = parameters.gain(descent.x);
  const double decay = detail::schur_of_gain(detail::paired_gain(inverse, d, pairing)).decay_rate;
  const double c =
      options.rate ? *options.rate / decay * (1.0 + rate_margin) : start.decay_rate / decay;
  d *= c;
  return {std::move(d),  start.value,        start.value,
          descent.value, descent.iterations, descent.stopped_because,
          std::nullopt};
}

}  // namespace formation::core
