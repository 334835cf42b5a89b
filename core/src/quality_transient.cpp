// The transient peak and the stability radius of the quality report, and
// the transient curve (docs/stabilizers.md).
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "eigen_kernels.hpp"
#include "formation/core/error.hpp"
#include "quality_detail.hpp"

namespace formation::core::detail {
namespace {

constexpr double eps = std::numeric_limits<double>::epsilon();
constexpr double infinity = std::numeric_limits<double>::infinity();

// μ₂(F) = λ_max((F + Fᴴ)/2), raised by its rounding bound: ‖e^{Fs}‖₂ ≤ e^{sμ₂}.
double log_norm(const cmatrix& f) {
  const cmatrix hermitian = 0.5 * (f + f.adjoint());
  const Eigen::SelfAdjointEigenSolver<cmatrix> eigen(hermitian, Eigen::EigenvaluesOnly);
  return eigen.eigenvalues().maxCoeff() + 4.0 * static_cast<double>(f.rows()) * eps * f.norm();
}

// ‖E‖₂ as √λ_max(EᴴE).
template <class M>
double two_norm(const M& e) {
  const M gram = e.adjoint() * e;
  const Eigen::SelfAdjointEigenSolver<M> eigen(gram, Eigen::EigenvaluesOnly);
  return std::sqrt(std::max(0.0, eigen.eigenvalues().maxCoeff()));
}

// A cheap upper bound of ‖E‖₂: min(‖E‖_F, √(‖E‖₁‖E‖∞)).
template <class M>
double cheap_norm_bound(const M& e) {
  const double one = e.cwiseAbs().colwise().sum().maxCoeff();
  const double inf = e.cwiseAbs().rowwise().sum().maxCoeff();
  return std::min(e.norm(), std::sqrt(one * inf));
}

struct norm_bounds {
  double lower = 0.0;  // ‖E v‖ for a unit v
  double upper = 0.0;  // ≥ ‖E‖₂
};

// √(c² + δ) ≥ ‖E‖₂ when the Cholesky factorisation of A = c²I − EᴴE (as
// computed) succeeds, +∞ otherwise. Success proves A + ΔA ≻ 0 for the
// factorisation's backward error ΔA and the product's rounding ΔB, with
// ‖ΔA‖₂ + ‖ΔB‖₂ ≤ γ_{n+1}(tr A + 2‖E‖_F²) =: δ (Higham, Thm 10.3), so
// λ_max(EᴴE) < c² + δ.
template <class M>
double proved_norm_bound(const M& e, double c) {
  const Eigen::Index n = e.cols();
  M a = M::Zero(n, n);
  a.template selfadjointView<Eigen::Lower>().rankUpdate(e.adjoint(), -1.0);
  a.diagonal().array() += c * c;
  const Eigen::LLT<M, Eigen::Lower> cholesky(a);
  if (cholesky.info() != Eigen::Success) return infinity;
  const double size = static_cast<double>(n);
  const double frobenius2 = e.squaredNorm();
  const double delta = 2.0 * (size + 1.0) * eps * (size * c * c + frobenius2);
  return std::sqrt(c * c + delta);
}

// An orthonormal n × b basis: `keep` (orthonormal, fewer than b columns)
// extended by the unit vectors of the columns of E largest in norm.
template <class M>
M start_basis(const M& e, const M& keep, Eigen::Index b) {
  const Eigen::Index n = e.cols();
  std::vector<Eigen::Index> columns(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) columns[static_cast<std::size_t>(i)] = i;
  const rvector norms = e.colwise().squaredNorm().transpose();
  std::partial_sort(columns.begin(), columns.begin() + b, columns.end(),
                    [&](Eigen::Index x, Eigen::Index y) { return norms(x) > norms(y); });
  M basis = M::Zero(n, b);
  basis.leftCols(keep.cols()) = keep;
  for (Eigen::Index i = keep.cols(); i < b; ++i) {
    basis(columns[static_cast<std::size_t>(i - keep.cols())], i) = 1.0;
  }
  if (b == 1) return basis;
  return basis.householderQr().householderQ() * M::Identity(n, b);
}

enum class iteration_end { closed, settled, too_narrow };

// Subspace iteration on B = EᴴE from the orthonormal basis V (n × b).
// With Θ = VᴴBV, R = BV − VΘ and the rest of B, compressed to V⊥, at most
// its trace β = ‖E‖_F² − tr Θ (B ⪰ 0), every unit x = Va + V⊥c has
// xᴴBx ≤ λ_max(Θ)|a|² + 2‖R‖_F|a||c| + β|c|², so
// λ_max(Θ) ≤ λ_max(B) ≤ λ_max([[λ_max(Θ), ‖R‖_F], [‖R‖_F, β]]): `closed`
// once that is within `precision`, which needs V to hold the singular
// vectors whose squares make up most of ‖E‖_F². `settled` when λ_max(Θ)
// stops growing first; `too_narrow` when a single vector cannot close it
// (β > λ_max(Θ)) and has not settled after two iterations.
template <class M>
iteration_end iterate(const M& e, M& basis, double precision, norm_bounds& out) {
  const Eigen::Index b = basis.cols();
  const double frobenius2 = e.squaredNorm();
  double previous = 0.0;
  for (int iteration = 0; iteration < 40; ++iteration) {
    const M w = e * basis;
    const M z = e.adjoint() * w;
    const M theta = w.adjoint() * w;
    const double top = b == 1 ? std::real(theta(0, 0))
                              : Eigen::SelfAdjointEigenSolver<M>(theta, Eigen::EigenvaluesOnly)
                                    .eigenvalues()
                                    .maxCoeff();
    const double rho = (z - basis * theta).norm();
    const double beta = std::max(0.0, frobenius2 - std::real(theta.trace()));
    const double half_gap = 0.5 * (top - beta);
    const double upper2 = 0.5 * (top + beta) + std::sqrt(half_gap * half_gap + rho * rho);
    out.lower = std::max(out.lower, std::sqrt(std::max(0.0, top)));
    out.upper = std::sqrt(upper2);
    if (out.upper <= out.lower * (1.0 + precision)) return iteration_end::closed;
    if (iteration > 0 && top <= previous * (1.0 + 0.1 * precision)) return iteration_end::settled;
    if (b == 1 && iteration >= 2 && beta > top) return iteration_end::too_narrow;
    previous = top;
    const double z_norm = z.norm();
    if (!(z_norm > 0.0)) return iteration_end::settled;
    basis = b == 1 ? M(z / z_norm) : M(z.householderQr().householderQ() * M::Identity(e.cols(), b));
  }
  return iteration_end::settled;
}

// ‖E‖₂ bracketed by `iterate` from the warm basis (empty: a single vector),
// widened once to 8 vectors when one is too narrow. When the bracket does
// not close, proved_norm_bound tries its upper end lower·(1 + precision);
// when that fails too, the eigenvalues of EᴴE decide.
template <class M>
norm_bounds bracket_norm(const M& e, M& basis, double precision) {
  if (basis.cols() == 0) basis = start_basis(e, M(e.rows(), 0), 1);
  norm_bounds out;
  iteration_end end = iterate(e, basis, precision, out);
  const Eigen::Index wide = std::min<Eigen::Index>(e.cols(), 8);
  if (end == iteration_end::too_narrow && basis.cols() < wide) {
    basis = start_basis(e, basis, wide);
    end = iterate(e, basis, precision, out);
  }
  if (end == iteration_end::closed) return out;
  const double proved = proved_norm_bound(e, out.lower * (1.0 + precision));
  if (proved < out.upper) {
    out.upper = proved;
    return out;
  }
  const double exact = two_norm(e);
  return {exact, exact};
}

// The bounds of peak_march::run on ‖E(t + h₀2^i)‖ from ‖E(t)‖ ≤ bound and
// ‖FE(t)‖ ≤ speed; covered[i] ≥ max ‖e^{Fu}‖ over u ≤ h₀2^i where known.
struct step_bounds {
  double bound;
  double speed;
  double mu;
  const std::vector<double>& covered;

  [[nodiscard]] double reach(std::size_t i, double h0) const {
    const double h = std::ldexp(h0, static_cast<int>(i));
    double r = std::min(bound * std::exp(mu * h), bound + speed * std::expm1(mu * h) / mu);
    if (i < covered.size()) r = std::min({r, bound * covered[i], bound + h * speed * covered[i]});
    return r;
  }
  // ≥ ∫₀ʰ (h − u) ‖e^{Fu}‖ du for h = h₀2^i.
  [[nodiscard]] double second_integral(std::size_t i, double h0) const {
    const double h = std::ldexp(h0, static_cast<int>(i));
    const double x = mu * h;
    // (e^x − 1 − x)/μ², by its series for small x where expm1 cancels.
    double r = x < 1e-3 ? h * h * (0.5 + x / 6.0 + x * x / 24.0) * std::exp(x)
                        : (std::expm1(x) - x) / (mu * mu);
    if (i < covered.size()) r = std::min(r, 0.5 * h * h * covered[i]);
    return r;
  }
};

// The march of peak_of in the arithmetic of F (real when F is real).
template <class M>
class peak_march {
 public:
  peak_march(const M& f, double mu, const decay_certificate& c)
      : f_(f),
        mu_(mu),
        c_(c),
        n_(f.rows()),
        slack_(1.0 + 64.0 * static_cast<double>(f.rows()) * eps),
        h0_(std::log(growth_) / mu) {
    steps_.push_back(exponential(M(f * h0_)));
  }

  // A coarse pass over [0, T] with about 128 steps: a good lower bound
  // early, so that the guaranteed pass below takes long steps while ‖E‖ is
  // well below the peak.
  void estimate(const interrupt& stop) {
    const double horizon = std::log(c_.tail_bound) / c_.tail_rate;
    std::size_t j = 0;
    while (j < 60 && std::ldexp(h0_, static_cast<int>(j) + 1) * 128.0 <= horizon) ++j;
    const M& step = ladder(j);
    M e = M::Identity(n_, n_);
    double t = 0.0;
    for (int k = 0; k < 128 && t < horizon; ++k) {
      stop.check_every(k, 16, "the transient peak");
      e = (e * step).eval();
      t += std::ldexp(h0_, static_cast<int>(j));
      record(bracket_norm(e, basis_, norm_precision_), t);
    }
  }

  // Between t and t + s, with G = FE(t) = E(t)F and M(s) ≥ max_{u ≤ s} ‖e^{Fu}‖
  // (e^{sμ}, or covered_ once known):
  //   ‖E(t+s)‖ ≤ ‖E(t)‖·M(s)                          (E(t+s) = E(t)e^{Fs})
  //   ‖E(t+s)‖ ≤ ‖E(t)‖ + ‖G‖·∫₀ˢ M                     (first order)
  //   ‖E(t+s)‖ ≤ max(‖E(t)‖, ‖E(t+h)‖ + ρ) + ρ, s ≤ h   (second order)
  // with ρ = ‖FG‖·∫₀ʰ (h − u) M(u) du: e^{Fs} = I + sF + ∫₀ˢ (s − u) F² e^{Fu} du
  // puts E(t+s) within ρ of E + sG, whose norm is convex in s. The first
  // two choose a step h₀2^j before it is taken; a longer second-order step
  // is predicted from the slope of ‖E‖ and checked after it with ‖E(t+h)‖.
  // Each keeps the bound below 1.01·best, and below 1.5‖E(t)‖ while ‖E‖
  // rises towards the peak, so that covered_ stays close to the true
  // curve. The march ends where the a-priori bound β e^{−αT} falls to best.
  transient_peak run(const interrupt& stop) {
    M e = M::Identity(n_, n_);
    double t = 0.0;
    double upper = 1.0;
    double known = nan_;  // the bound of the E a second-order step reached, if it did
    double previous_bound = 1.0;
    double previous_h = 0.0;
    for (long k = 0; t < std::log(c_.tail_bound / best_) / c_.tail_rate; ++k) {
      stop.check_every(k, 16, "the transient peak");
      const double target = 1.01 * best_ / slack_;
      const double bound = std::isnan(known) ? bound_of(e, t, target) : known;
      known = nan_;
      const M g = f_ * e;
      const step_bounds first{bound, cheap_norm_bound(g) * slack_, mu_, covered_};
      if (bound > 0.5 * target) rising_ = false;
      const double limit = rising_ ? std::min(target, 1.5 * bound) : target;
      std::size_t j = 0;
      while (j < 60 && first.reach(j + 1, h0_) <= limit) ++j;
      double reached = first.reach(j, h0_);
      M next;
      const double slope = previous_h > 0.0 ? (bound - previous_bound) / previous_h : 0.0;
      known = second_order(e, g, first, {t, limit, slope}, j, reached, next);
      if (std::isnan(known)) next = e * ladder(j);
      upper = std::max(upper, reached);
      e = std::move(next);
      previous_bound = bound;
      previous_h = std::ldexp(h0_, static_cast<int>(j));
      t += previous_h;
      while (covered_.size() < 61 && std::ldexp(h0_, static_cast<int>(covered_.size())) <= t) {
        covered_.push_back(upper);
      }
    }
    transient_peak out;
    out.lower = best_;
    out.time = best_time_;
    out.upper = std::max(upper, best_);
    out.bound = c_.tail_bound;
    out.bound_rate = c_.tail_rate;
    return out;
  }

 private:
  static constexpr double growth_ = 1.004;  // e^{h₀μ}
  // Of a norm bracket: the peak's lower end is the norm at its time to this
  // precision, and the upper ends stay well inside the 1.01 of the peak, so
  // that the steps near the peak stay long.
  static constexpr double norm_precision_ = 1e-9;
  static constexpr double nan_ = std::numeric_limits<double>::quiet_NaN();

  struct point {
    double t;
    double target;
    double slope;  // of ‖E‖ over the previous step, to predict ‖E(t+h)‖
  };

  // An upper bound of ‖E‖ at time t; a bracket, recorded, when the cheap
  // bound is near the target.
  double bound_of(const M& e, double t, double target) {
    double bound = cheap_norm_bound(e) * slack_;
    if (bound * growth_ > target) {
      const norm_bounds b = bracket_norm(e, basis_, norm_precision_);
      record(b, t);
      bound = std::min(bound, b.upper * slack_);
    }
    return bound;
  }

  // The longest second-order step past j whose predicted bound stays below
  // target, checked with the E it reaches (kept in `next`, its bound
  // returned); NaN and j unchanged when no longer step passes.
  double second_order(const M& e, const M& g, const step_bounds& first, const point& at,
                      std::size_t& j, double& reached, M& next) {
    const double curvature = cheap_norm_bound(M(f_ * g)) * slack_;
    auto remainder = [&](std::size_t i) { return curvature * first.second_integral(i, h0_); };
    auto predicted = [&](std::size_t i) {
      const double h = std::ldexp(h0_, static_cast<int>(i));
      const double rho = remainder(i);
      return std::max(first.bound + rho, first.bound + std::max(0.0, at.slope) * h + 2.0 * rho);
    };
    std::size_t candidate = j;
    while (candidate < 59 && predicted(candidate + 1) <= at.target) ++candidate;
    for (std::size_t i = candidate; i > j; --i) {
      next = e * ladder(i);
      const double h = std::ldexp(h0_, static_cast<int>(i));
      const double end = bound_of(next, at.t + h, at.target);
      const double rho = remainder(i);
      const double r = std::max(first.bound + rho, end + 2.0 * rho);
      if (r <= at.target) {
        j = i;
        reached = r;
        return end;
      }
    }
    return nan_;
  }

  // e^{F h₀ 2^j}, by squaring.
  const M& ladder(std::size_t j) {
    while (steps_.size() <= j) steps_.push_back(steps_.back() * steps_.back());
    return steps_[j];
  }

  void record(const norm_bounds& b, double t) {
    if (b.lower > best_) {
      best_ = b.lower;
      best_time_ = t;
    }
  }

  const M& f_;
  double mu_;
  decay_certificate c_;
  Eigen::Index n_;
  double slack_;
  double h0_;
  std::vector<M> steps_;
  M basis_;  // of bracket_norm, carried from step to step
  // covered_[i] ≥ max ‖E(u)‖ over u ∈ [0, h₀2^i], once the march has passed h₀2^i.
  std::vector<double> covered_;
  bool rising_ = true;  // ‖E‖ has not yet come within half of the target
  double best_ = 1.0;
  double best_time_ = 0.0;
};

template <class M>
transient_peak march(const M& f, double mu, const decay_certificate& c, const interrupt& stop) {
  transient_peak out;
  out.bound = c.tail_bound;
  out.bound_rate = c.tail_rate;
  if (mu <= 0.0) return out;  // ‖e^{Ft}‖ is non-increasing: the peak is 1 at t = 0
  if (!std::isfinite(c.tail_bound) || !(c.tail_rate > 0.0)) {
    out.upper = infinity;  // no horizon can be proved
    return out;
  }
  peak_march<M> m(f, mu, c);
  m.estimate(stop);
  return m.run(stop);
}

}  // namespace

transient_peak peak_of(const loop_schur& s, const decay_certificate& c, const interrupt& stop) {
  const double mu = log_norm(s.f);
  if (s.real) return march<rmatrix>(s.f.real(), mu, c, stop);
  return march<cmatrix>(s.f, mu, c, stop);
}

namespace {

double sigma_min(const loop_schur& s, double omega) {
  cmatrix m = -s.f;
  m.diagonal().array() += complex(0.0, omega);
  const rvector sv = singular_values(m);
  return sv(sv.size() - 1);
}

// Sorted imaginary parts of the eigenvalues of [[F, γI], [−γI, −Fᴴ]] that lie
// on the imaginary axis up to rounding. Counting an eigenvalue wrongly as
// imaginary only adds a point to test; the tolerance is generous for that.
std::vector<double> imaginary_axis_points(const loop_schur& s, double gamma) {
  const Eigen::Index n = s.f.rows();
  cmatrix h(2 * n, 2 * n);
  h << s.f, gamma * cmatrix::Identity(n, n), -gamma * cmatrix::Identity(n, n), -s.f.adjoint();
  const cvector lambda = s.real ? detail::kernels<double>::eigenvalues(h.real())
                                : detail::kernels<complex>::eigenvalues(h);
  const double tolerance = 1e-8 * h.norm();
  std::vector<double> omegas;
  for (const complex& l : lambda) {
    if (std::abs(l.real()) <= tolerance) omegas.push_back(l.imag());
  }
  std::sort(omegas.begin(), omegas.end());
  return omegas;
}

}  // namespace

// Level-set iteration (as Boyd–Balakrishnan's for the H∞ norm, here for a
// minimum): at γ' = (1 − tol)γ the frequencies where σ_min(iωI − F) < γ'
// form intervals whose end points are the imaginary eigenvalues iω of the
// Hamiltonian at γ'; σ_min at the midpoints of consecutive end points gives
// a new, attained γ below γ'. When none is below γ', no ω has
// σ_min < γ', so the radius lies in [γ', γ].
double stability_radius(const loop_schur& s, double decay_rate, double tolerance,
                        const interrupt& stop) {
  // Start at the frequency of the slowest eigenvalue: there σ_min ≤ decay_rate.
  const cvector lambda = s.t.diagonal();
  Eigen::Index slowest = 0;
  lambda.real().maxCoeff(&slowest);
  double gamma = std::min(sigma_min(s, lambda(slowest).imag()), sigma_min(s, 0.0));
  gamma = std::min(gamma, decay_rate);
  for (int iteration = 0; iteration < 100; ++iteration) {
    stop.check("the stability radius");
    const double level = (1.0 - tolerance) * gamma;
    const std::vector<double> omegas = imaginary_axis_points(s, level);
    double lowest = infinity;
    for (std::size_t i = 0; i + 1 < omegas.size(); ++i) {
      const double mid = 0.5 * (omegas[i] + omegas[i + 1]);
      if (s.real && mid < -1e-12 * std::abs(omegas[i])) continue;  // σ_min is even in ω
      lowest = std::min(lowest, sigma_min(s, mid));
    }
    if (!(lowest < level)) break;
    gamma = lowest;
  }
  return gamma;
}

}  // namespace formation::core::detail

namespace formation::core {
namespace {

void require_curve(const cmatrix& gain, const char* field, double horizon, int points) {
  if (gain.rows() < 1 || gain.rows() != gain.cols()) {
    throw precondition_error(field, std::string(field) + " must be a square matrix");
  }
  require_finite(gain, field);
  if (!std::isfinite(horizon) || !(horizon > 0.0)) {
    throw precondition_error("horizon", "horizon must be finite and > 0");
  }
  if (points < 2 || points > max_transient_points) {
    throw precondition_error("points",
                             "points must be 2 to " + std::to_string(max_transient_points));
  }
}

template <class M>
transient_curve curve_of(const M& f, double horizon, int points, const interrupt& stop) {
  const double h = horizon / (points - 1);
  const M step = detail::exponential(M(f * h));
  transient_curve out;
  out.times.reserve(static_cast<std::size_t>(points));
  out.norms.reserve(static_cast<std::size_t>(points));
  M e = M::Identity(f.rows(), f.cols());
  M basis;
  for (int k = 0; k < points; ++k) {
    stop.check_every(k, 16, "the transient curve");
    if (k > 0) e = (e * step).eval();
    out.times.push_back(k * h);
    out.norms.push_back(detail::bracket_norm(e, basis, 1e-6).lower);
  }
  return out;
}

transient_curve curve_of(const cmatrix& f, double horizon, int points, const interrupt& stop) {
  if (f.imag().cwiseAbs().maxCoeff() == 0.0)
    return curve_of<rmatrix>(f.real(), horizon, points, stop);
  return curve_of<cmatrix>(f, horizon, points, stop);
}

}  // namespace

transient_curve single_transient_curve(const cmatrix& gain, double horizon, int points,
                                       const interrupt& stop) {
  require_curve(gain, "gain", horizon, points);
  return curve_of(cmatrix(-gain), horizon, points, stop);
}

transient_curve double_transient_curve(const cmatrix& position_gain, const cmatrix& velocity_gain,
                                       double horizon, int points, const interrupt& stop) {
  require_curve(position_gain, "position_gain", horizon, points);
  require_curve(velocity_gain, "velocity_gain", horizon, points);
  if (velocity_gain.rows() != position_gain.rows()) {
    throw precondition_error("velocity_gain", "velocity_gain must be as large as position_gain");
  }
  const Eigen::Index n = position_gain.rows();
  cmatrix f = cmatrix::Zero(2 * n, 2 * n);
  f.topRightCorner(n, n).setIdentity();
  f.bottomLeftCorner(n, n) = -position_gain;
  f.bottomRightCorner(n, n) = -velocity_gain;
  return curve_of(f, horizon, points, stop);
}

}  // namespace formation::core
