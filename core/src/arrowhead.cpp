#include "arrowhead.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

namespace formation::core::detail {
namespace {

constexpr int max_sweeps = 80;

// 1/q without the overflow and NaN handling of std::complex division,
// which would dominate the O(k²) sweeps; q is never 0 or huge here.
inline complex reciprocal(const complex q) {
  const double norm = q.real() * q.real() + q.imag() * q.imag();
  return {q.real() / norm, -q.imag() / norm};
}

// The poles λ_i and weights h_i = u_i v_i of p'/p in split real arrays: the
// sweeps below are O(k²) complex operations in plain real arithmetic.
struct secular_terms {
  Eigen::ArrayXd pole_re, pole_im, weight_re, weight_im;
  complex delta, a;

  explicit secular_terms(const arrowhead& h)
      : pole_re(h.lambda.real()),
        pole_im(h.lambda.imag()),
        weight_re(h.u.cwiseProduct(h.v).real()),
        weight_im(h.u.cwiseProduct(h.v).imag()),
        delta(h.delta),
        a(h.a) {}

  // p'/p at z, the term of the pole nearest z taken in closed form: with
  // q = z − λ*, f = A + δh*/q and f' = B − δh*/q², so that
  //   f'/f + 1/q = (B q + A) / (A q + δ h*)
  // without the cancellation of two terms of size 1/q near that pole. The
  // nearest pole is found in the same pass: its term is held apart, and
  // added to the sums when a nearer one displaces it.
  // Returns ∞ (a Newton step of 0: z is a root) when p(z) = 0.
  [[nodiscard]] complex log_derivative(const complex z) const {
    const Eigen::Index k = pole_re.size();
    double a_re = a.real(), a_im = a.imag();  // a + Σ_{i≠*} h_i / q_i
    double b_re = 0.0, b_im = 0.0;            // Σ_{i≠*} h_i / q_i²
    double p_re = 0.0, p_im = 0.0;            // Σ_{i≠*} 1 / q_i
    Eigen::Index nearest = -1;
    double nearest_distance = std::numeric_limits<double>::infinity();
    double held[6] = {0, 0, 0, 0, 0, 0};  // the nearest pole's three terms
    for (Eigen::Index i = 0; i < k; ++i) {
      const double q_re = z.real() - pole_re(i);
      const double q_im = z.imag() - pole_im(i);
      const double distance = q_re * q_re + q_im * q_im;
      const double inv_re = q_re / distance;
      const double inv_im = -q_im / distance;
      const double t_re = weight_re(i) * inv_re - weight_im(i) * inv_im;
      const double t_im = weight_re(i) * inv_im + weight_im(i) * inv_re;
      double term[6] = {t_re,   t_im,  t_re * inv_re - t_im * inv_im, t_re * inv_im + t_im * inv_re,
                        inv_re, inv_im};
      if (distance < nearest_distance) {
        nearest_distance = distance;
        nearest = i;
        std::swap(held, term);  // term: now the displaced pole's (zero at first)
      }
      a_re += term[0];
      a_im += term[1];
      b_re += term[2];
      b_im += term[3];
      p_re += term[4];
      p_im += term[5];
    }
    const complex big_a = delta * complex(a_re, a_im) - z;
    const complex big_b = -delta * complex(b_re, b_im) - 1.0;
    if (nearest < 0) return big_b / big_a;  // k = 0: p = f
    const complex q(z.real() - pole_re(nearest), z.imag() - pole_im(nearest));
    const complex pole_weight = delta * complex(weight_re(nearest), weight_im(nearest));
    const complex denominator = big_a * q + pole_weight;
    if (denominator == complex(0.0)) return complex(std::numeric_limits<double>::infinity());
    return (big_b * q + big_a) / denominator + complex(p_re, p_im);
  }
};

// Σ_{j≠i} 1 / (z_i − z_j).
complex repulsion(const Eigen::ArrayXd& re, const Eigen::ArrayXd& im, Eigen::Index i) {
  double sum_re = 0.0, sum_im = 0.0;
  for (Eigen::Index j = 0; j < re.size(); ++j) {
    if (j == i) continue;
    const double d_re = re(i) - re(j);
    const double d_im = im(i) - im(j);
    const double distance = d_re * d_re + d_im * d_im;
    sum_re += d_re / distance;
    sum_im -= d_im / distance;
  }
  return {sum_re, sum_im};
}

}  // namespace

std::optional<cvector> arrowhead_eigenvalues(const arrowhead& h, const cvector& start) {
  const Eigen::Index m = h.lambda.size() + 1;
  const secular_terms terms(h);
  Eigen::ArrayXd re = start.real();
  Eigen::ArrayXd im = start.imag();
  double scale = std::sqrt((re.square() + im.square()).maxCoeff());
  if (!(scale > 0.0) || !std::isfinite(scale)) return std::nullopt;
  // Aberth needs distinct starting values.
  for (Eigen::Index i = 0; i < m; ++i) {
    for (Eigen::Index j = 0; j < i; ++j) {
      const double d_re = re(i) - re(j);
      const double d_im = im(i) - im(j);
      if (d_re * d_re + d_im * d_im <= 1e-20 * scale * scale) {
        im(i) += 1e-8 * scale * static_cast<double>(1 + i);
      }
    }
  }
  const double tolerance = 8.0 * std::numeric_limits<double>::epsilon();
  // A root whose step fell below the tolerance stays put: the others keep
  // iterating against it. Steps and bounds are squared moduli.
  std::vector<char> settled(static_cast<std::size_t>(m), 0);
  double bound = tolerance * tolerance * scale * scale;
  for (int sweep = 0; sweep < max_sweeps; ++sweep) {
    double largest_step = 0.0;
    for (Eigen::Index i = 0; i < m; ++i) {
      if (settled[static_cast<std::size_t>(i)]) continue;
      const complex derivative = terms.log_derivative({re(i), im(i)});
      if (!std::isfinite(std::norm(derivative))) {  // z_i is a root
        settled[static_cast<std::size_t>(i)] = 1;
        continue;
      }
      if (derivative == complex(0.0)) return std::nullopt;
      const complex newton = 1.0 / derivative;
      const complex step = newton / (1.0 - newton * repulsion(re, im, i));
      const double step_size = std::norm(step);
      if (!std::isfinite(step_size)) return std::nullopt;
      re(i) -= step.real();
      im(i) -= step.imag();
      largest_step = std::max(largest_step, step_size);
      if (step_size <= bound) settled[static_cast<std::size_t>(i)] = 1;
    }
    scale = std::sqrt((re.square() + im.square()).maxCoeff());
    bound = tolerance * tolerance * scale * scale;
    if (largest_step <= bound) {
      cvector z(m);
      z.real() = re.matrix();
      z.imag() = im.matrix();
      return z;
    }
  }
  return std::nullopt;
}

namespace {

// Solves [[diag(λ) − μ, p], [qᵀ, c − μ]] [x; ξ] = 1 in O(k): the last row
// after eliminating x_i = (1 − p_i ξ) / (λ_i − μ).
cvector solve_shifted(const cvector& lambda, const cvector& p, const cvector& q, complex c,
                      complex mu) {
  const Eigen::Index k = lambda.size();
  cvector inverse(k);
  complex rhs = 1.0;
  complex pivot = c - mu;
  for (Eigen::Index i = 0; i < k; ++i) {
    inverse(i) = reciprocal(lambda(i) - mu);
    rhs -= q(i) * inverse(i);
    pivot -= q(i) * p(i) * inverse(i);
  }
  const complex xi = rhs / pivot;
  cvector x(k + 1);
  for (Eigen::Index i = 0; i < k; ++i) x(i) = (1.0 - p(i) * xi) * inverse(i);
  x(k) = xi;
  return x;
}

}  // namespace

arrowhead_basis arrowhead_eigenvectors(const arrowhead& h, const cvector& mu) {
  const Eigen::Index m = h.lambda.size() + 1;
  const double scale = mu.cwiseAbs().maxCoeff();
  const cvector scaled_v = h.delta * h.v;
  const complex corner = h.delta * h.a;
  arrowhead_basis basis{cmatrix(m, m), cmatrix(m, m)};
  for (Eigen::Index c = 0; c < m; ++c) {
    // One step of inverse iteration from a shift just off the root: exact
    // where a root sits on a pole λ_i (a zero u_i v_i), where the closed
    // form u_i / (μ − λ_i) is 0/0.
    const complex shift = mu(c) + complex(1e-13 * scale, 1e-13 * scale);
    cvector x = solve_shifted(h.lambda, h.u, scaled_v, corner, shift);
    cvector y = solve_shifted(h.lambda, scaled_v, h.u, corner, shift);
    x /= x.norm();
    y /= (y.transpose() * x).value();
    basis.right.col(c) = x;
    basis.left.row(c) = y.transpose();
  }
  return basis;
}

}  // namespace formation::core::detail
