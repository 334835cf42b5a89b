// The transient peak and the stability radius of the quality report
// (docs/stabilizers.md).
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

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

// The march of peak_of in the arithmetic of F (real when F is real).
// Between t and t + h: ‖e^{F(t+s)}‖ ≤ ‖e^{Ft}‖·e^{sμ}, so the step is the
// largest h₀2^j keeping that below 1.01·best; the march ends at the time T
// where the a-priori bound β e^{−αT} falls to the best value found.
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
  const Eigen::Index n = f.rows();
  const double growth = 1.004;
  const double h0 = std::log(growth) / mu;
  const double slack = 1.0 + 64.0 * static_cast<double>(n) * eps;
  std::vector<M> steps{exponential(M(f * h0))};  // steps[j] = e^{F h₀ 2^j}
  M e = M::Identity(n, n);
  double t = 0.0;
  double best = 1.0;
  double upper = 1.0;
  for (long k = 0; t < std::log(c.tail_bound / best) / c.tail_rate; ++k) {
    stop.check_every(k, 16, "the transient peak");
    const double target = 1.01 * best / slack;
    double bound = cheap_norm_bound(e) * slack;
    if (bound * growth > target) {
      const double value = two_norm(e);
      if (value > best) {
        best = value;
        out.time = t;
      }
      bound = std::min(bound, value * slack);
    }
    std::size_t j = 0;
    while (j < 60 && bound * std::exp(mu * std::ldexp(h0, static_cast<int>(j) + 1)) <= target) ++j;
    while (steps.size() <= j) steps.push_back(steps.back() * steps.back());
    const double h = std::ldexp(h0, static_cast<int>(j));
    upper = std::max(upper, bound * std::exp(mu * h));
    e = (e * steps[j]).eval();
    t += h;
  }
  out.lower = best;
  out.upper = std::max(upper, best);
  return out;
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
  const Eigen::VectorXd sv = Eigen::BDCSVD<cmatrix>(m).singularValues();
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
