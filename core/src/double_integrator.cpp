#include "formation/core/double_integrator.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include "formation/core/error.hpp"
#include "formation/core/pairing.hpp"
#include "formation/core/spectrum.hpp"

namespace formation::core {

double gamma_min(const cvector& sigma) {
  double bound = 0.0;
  for (const complex s : sigma) {
    if (!(s.real() > 0.0)) return std::numeric_limits<double>::infinity();
    // γ² Re σ |σ|² > (Im σ)²  (docs/mathematics.md §3)
    bound = std::max(bound, std::abs(s.imag()) / (std::abs(s) * std::sqrt(s.real())));
  }
  return bound;
}

bool quadratic_is_hurwitz(complex a, complex b) {
  const double a1 = a.real(), b1 = a.imag(), a2 = b.real(), b2 = b.imag();
  return a1 > 0.0 && a1 * a1 * a2 + a1 * b1 * b2 - b2 * b2 > 0.0;
}

cmatrix double_integrator_closed_loop(const cmatrix& inverse, const cvector& d1,
                                      const cvector& d2) {
  const Eigen::Index n = inverse.rows();
  cmatrix m = cmatrix::Zero(2 * n, 2 * n);
  m.topRightCorner(n, n).setIdentity();
  m.bottomLeftCorner(n, n) = -(inverse * d1.asDiagonal());
  m.bottomRightCorner(n, n) = -(inverse * d2.asDiagonal());
  return m;
}

cmatrix double_integrator_closed_loop(const cmatrix& inverse, const cvector& d1, const cvector& d2,
                                      const std::vector<int>& pairing) {
  const Eigen::Index n = inverse.rows();
  cmatrix m = cmatrix::Zero(2 * n, 2 * n);
  m.topRightCorner(n, n).setIdentity();
  m.bottomLeftCorner(n, n) = -paired_gain(inverse, d1, pairing);
  m.bottomRightCorner(n, n) = -paired_gain(inverse, d2, pairing);
  return m;
}

double default_gamma(const cvector& sigma) {
  const double slowest = sigma.cwiseAbs().minCoeff();
  return 2.0 * std::max(gamma_min(sigma), 1.0 / std::sqrt(slowest));
}

namespace {

void require_gamma(const double_options& options) {
  if (options.gamma && !(std::isfinite(*options.gamma))) {
    throw precondition_error("gamma", "gamma must be finite");
  }
}

// D₂ = γD₁ from the single-integrator D₁ found for `inverse`, with D₁
// scaled when the caller's γ is too small, and the final 2n×2n check.
stabilization<double_stabilizer> with_velocity_gain(const cmatrix& inverse,
                                                    stabilization<single_stabilizer> single,
                                                    const double_options& options) {
  if (auto* failure = std::get_if<no_stabilizer>(&single)) return *failure;
  auto& d1 = std::get<single_stabilizer>(single);

  double_stabilizer out;
  out.gamma_min = gamma_min(d1.verified.eigenvalues);
  if (options.gamma && *options.gamma <= out.gamma_min) {
    if (options.single.rate) {
      std::ostringstream reason;
      reason << "gamma = " << *options.gamma << " is not above gamma_min = " << out.gamma_min
             << " for the D1 found at the requested rate: the closed loop lambda^2 + "
                "gamma*sigma*lambda + sigma has a root with Re >= 0 for some eigenvalue sigma "
                "of D1*P*inverse(Phi) (P the pairing's permutation); without a rate D1 is "
                "scaled up until gamma is twice gamma_min";
      return no_stabilizer{failure_kind::gamma_too_small, reason.str()};
    }
    // γ_min(cσ) = γ_min(σ)/√c (docs/mathematics.md §3): scaling D₁ by c = (2γ_min/γ)²
    // puts the caller's γ at twice the bound of the scaled D₁.
    const double c = std::pow(2.0 * out.gamma_min / *options.gamma, 2.0);
    d1.d *= c;
    d1.verified = verify_single(inverse, d1.d, d1.pairing, options.single.stop);
    out.gamma_min = gamma_min(d1.verified.eigenvalues);
  }
  out.gamma = options.gamma ? *options.gamma : default_gamma(d1.verified.eigenvalues);
  out.d2 = out.gamma * d1.d;
  out.verified = verify_double(inverse, d1.d, out.d2, d1.pairing, options.single.stop);
  out.d1 = std::move(d1);
  if (!out.verified.stable) {
    return no_stabilizer{failure_kind::not_found,
                         "the double-integrator closed loop is not stable in the final check"};
  }
  return out;
}

}  // namespace

stabilization<double_stabilizer> stabilize_double(const cmatrix& inverse,
                                                  const double_options& options) {
  require_gamma(options);
  return with_velocity_gain(inverse, stabilize_single(inverse, options.single), options);
}

// D₁ from stabilize_single(t): for a weighted Φ = W·T with a real T it is
// W·D_T, and then Φ⁻¹D₁ = T⁻¹D_T and Φ⁻¹D₂ = T⁻¹(γD_T): the very loop of T.
stabilization<double_stabilizer> stabilize_double(const transform& t,
                                                  const double_options& options) {
  require_gamma(options);
  return with_velocity_gain(t.inverse(), stabilize_single(t, options.single), options);
}

}  // namespace formation::core
