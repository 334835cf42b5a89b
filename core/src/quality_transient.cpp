// The transient peak and the stability radius of the quality report, and
// the transient curve (docs/stabilizers.md).
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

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

// ‖E‖₂ bracketed by power iteration on B = EᴴE from the warm start v.
// With θ = vᴴBv, ρ = ‖Bv − θv‖ and the rest of B, compressed to v⊥, at most
// its trace ‖E‖_F² − θ =: β, λ_max(B) ≤ λ_max([[θ, ρ], [ρ, β]]): tight when
// one singular value dominates. Otherwise the eigenvalues of B decide.
template <class M>
using column_of = Eigen::Matrix<typename M::Scalar, Eigen::Dynamic, 1>;

template <class M>
norm_bounds bracket_norm(const M& e, column_of<M>& v, double precision) {
  using vector = column_of<M>;
  const double frobenius2 = e.squaredNorm();
  norm_bounds out;
  for (int iteration = 0; iteration < 40; ++iteration) {
    const vector w = e * v;
    const vector z = e.adjoint() * w;
    const double theta = w.squaredNorm();
    const double rho = (z - theta * v).norm();
    const double beta = std::max(0.0, frobenius2 - theta);
    const double half_gap = 0.5 * (theta - beta);
    const double upper2 = 0.5 * (theta + beta) + std::sqrt(half_gap * half_gap + rho * rho);
    out.lower = std::max(out.lower, std::sqrt(theta));
    out.upper = std::sqrt(upper2);
    if (out.upper <= out.lower * (1.0 + precision)) return out;
    const double z_norm = z.norm();
    if (!(z_norm > 0.0)) break;
    v = z / z_norm;
  }
  const double exact = two_norm(e);
  return {exact, exact};
}

// The march of peak_of in the arithmetic of F (real when F is real).
template <class M>
class peak_march {
 public:
  using vector = column_of<M>;

  peak_march(const M& f, double mu, const decay_certificate& c)
      : f_(f),
        mu_(mu),
        c_(c),
        n_(f.rows()),
        slack_(1.0 + 64.0 * static_cast<double>(f.rows()) * eps),
        h0_(std::log(growth_) / mu) {
    steps_.push_back(exponential(M(f * h0_)));
    v_ = vector::Ones(n_) / std::sqrt(static_cast<double>(n_));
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
      record(bracket_norm(e, v_, 1e-10), t);
    }
  }

  // Between t and t + h: ‖E(t+s)‖ ≤ ‖E(t)‖·e^{sμ}, and since
  // d/ds E(t+s) = F E(t) e^{Fs}, also ‖E(t+s)‖ ≤ ‖E(t)‖ + ‖FE(t)‖(e^{sμ} − 1)/μ.
  // The step is the largest h₀2^j keeping the smaller bound below 1.01·best;
  // the march ends where the a-priori bound β e^{−αT} falls to best.
  transient_peak run(const interrupt& stop) {
    M e = M::Identity(n_, n_);
    double t = 0.0;
    double upper = 1.0;
    for (long k = 0; t < std::log(c_.tail_bound / best_) / c_.tail_rate; ++k) {
      stop.check_every(k, 16, "the transient peak");
      const double target = 1.01 * best_ / slack_;
      double bound = cheap_norm_bound(e) * slack_;
      if (bound * growth_ > target) {
        const norm_bounds b = bracket_norm(e, v_, 1e-10);
        record(b, t);
        bound = std::min(bound, b.upper * slack_);
      }
      const double speed = cheap_norm_bound(M(f_ * e)) * slack_;
      auto reach = [&](double h) {
        return std::min(bound * std::exp(mu_ * h), bound + speed * std::expm1(mu_ * h) / mu_);
      };
      std::size_t j = 0;
      while (j < 60 && reach(std::ldexp(h0_, static_cast<int>(j) + 1)) <= target) ++j;
      const double h = std::ldexp(h0_, static_cast<int>(j));
      upper = std::max(upper, reach(h));
      e = (e * ladder(j)).eval();
      t += h;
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
  vector v_;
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
  const cvector lambda = s.real
                             ? cvector(Eigen::EigenSolver<rmatrix>(h.real(), false).eigenvalues())
                             : cvector(Eigen::ComplexEigenSolver<cmatrix>(h, false).eigenvalues());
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
  detail::column_of<M> v =
      detail::column_of<M>::Ones(f.rows()) / std::sqrt(static_cast<double>(f.rows()));
  for (int k = 0; k < points; ++k) {
    stop.check_every(k, 16, "the transient curve");
    if (k > 0) e = (e * step).eval();
    out.times.push_back(k * h);
    out.norms.push_back(detail::bracket_norm(e, v, 1e-6).lower);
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
