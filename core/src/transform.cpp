#include "formation/core/transform.hpp"

#include <Eigen/LU>
#include <cmath>
#include <sstream>
#include <string>
#include <utility>

#include "formation/core/error.hpp"

namespace formation::core {
namespace {

std::vector<double> checked_masses(int n, const std::vector<double>& masses) {
  if (masses.empty()) return std::vector<double>(static_cast<std::size_t>(n), 1.0);
  if (masses.size() != static_cast<std::size_t>(n)) {
    throw precondition_error("masses", "masses must have one entry per agent: expected " +
                                           std::to_string(n) + ", got " +
                                           std::to_string(masses.size()));
  }
  for (std::size_t i = 0; i < masses.size(); ++i) {
    if (!std::isfinite(masses[i]) || masses[i] <= 0.0) {
      std::ostringstream msg;
      msg << "masses must be finite and positive, masses[" << i << "] = " << masses[i];
      throw precondition_error("masses/" + std::to_string(i), msg.str());
    }
  }
  return masses;
}

std::vector<int> checked_order(int n, const std::vector<int>& order) {
  std::vector<int> chain(static_cast<std::size_t>(n));
  if (order.empty()) {
    for (int k = 0; k < n; ++k) chain[static_cast<std::size_t>(k)] = k;
    return chain;
  }
  if (order.size() != static_cast<std::size_t>(n)) {
    throw precondition_error("order", "the chain order must list each of the " + std::to_string(n) +
                                          " agents once, got " + std::to_string(order.size()) +
                                          " entries");
  }
  std::vector<bool> seen(static_cast<std::size_t>(n), false);
  for (std::size_t k = 0; k < order.size(); ++k) {
    const int agent = order[k];
    if (agent < 0 || agent >= n || seen[static_cast<std::size_t>(agent)]) {
      throw precondition_error("order/" + std::to_string(k),
                               "the chain order must be a permutation of 0.." +
                                   std::to_string(n - 1) + ": entry " + std::to_string(agent) +
                                   (agent < 0 || agent >= n ? " is out of range" : " repeats"));
    }
    seen[static_cast<std::size_t>(agent)] = true;
  }
  return order;
}

std::vector<double> in_chain_order(const std::vector<double>& masses,
                                   const std::vector<int>& order) {
  std::vector<double> chain(masses.size());
  for (std::size_t k = 0; k < masses.size(); ++k) {
    chain[k] = masses[static_cast<std::size_t>(order[k])];
  }
  return chain;
}

// √μ_k for k = 0..n−2 (0-based): 1/μ_k = 1/M_k + 1/m_{k+1}, M_k = m_0 + … + m_k.
std::vector<double> jacobi_scales(const std::vector<double>& m) {
  std::vector<double> scales(m.size() - 1);
  double prefix = 0.0;
  for (std::size_t k = 0; k + 1 < m.size(); ++k) {
    prefix += m[k];
    scales[k] = std::sqrt(1.0 / (1.0 / prefix + 1.0 / m[k + 1]));
  }
  return scales;
}

cmatrix jacobi_matrix(const std::vector<double>& m) {
  const auto n = static_cast<Eigen::Index>(m.size());
  const std::vector<double> scales = jacobi_scales(m);
  cmatrix phi = cmatrix::Zero(n, n);
  double prefix = 0.0;
  for (Eigen::Index k = 0; k + 1 < n; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    prefix += m[ku];
    for (Eigen::Index i = 0; i <= k; ++i) {
      phi(k, i) = -scales[ku] * m[static_cast<std::size_t>(i)] / prefix;
    }
    phi(k, k + 1) = scales[ku];
  }
  prefix += m.back();
  for (Eigen::Index i = 0; i < n; ++i) phi(n - 1, i) = m[static_cast<std::size_t>(i)] / prefix;
  return phi;
}

}  // namespace

transform::transform(transform_kind kind, cmatrix phi, std::vector<double> masses,
                     std::vector<int> order, std::optional<cvector> weights)
    : kind_(kind),
      phi_(std::move(phi)),
      masses_(std::move(masses)),
      order_(std::move(order)),
      weights_(std::move(weights)) {
  require_square(phi_, "matrix");
  require_finite(phi_, "matrix");
  condition_number_ = core::condition_number(phi_);
  if (!std::isfinite(condition_number_)) {
    throw precondition_error("matrix", "matrix is singular (condition number infinite)");
  }
  if (condition_number_ > max_condition_number) {
    std::ostringstream msg;
    msg << "matrix is numerically singular: condition number " << condition_number_ << " exceeds "
        << max_condition_number;
    throw precondition_error("matrix", msg.str());
  }
  inverse_ = phi_.fullPivLu().inverse();
  real_ = core::is_real(phi_);
  if (kind_ == transform_kind::jacobi) {
    chain_masses_ = in_chain_order(masses_, order_);
    jacobi_scales_ = jacobi_scales(chain_masses_);
    prefix_masses_.resize(chain_masses_.size());
    double running = 0.0;
    for (std::size_t i = 0; i < chain_masses_.size(); ++i) {
      prefix_masses_[i] = (running += chain_masses_[i]);
    }
  }
}

transform transform::jacobi(int n, const std::vector<double>& masses,
                            const std::vector<int>& order) {
  if (n < 2) {
    throw precondition_error(
        "n", "a Jacobi transform needs n >= 2 agents, got n = " + std::to_string(n));
  }
  std::vector<double> m = checked_masses(n, masses);
  std::vector<int> chain = checked_order(n, order);
  // Φ z = Φ_chain (z in chain order): column order[k] of Φ is column k of Φ_chain.
  const cmatrix in_chain = jacobi_matrix(in_chain_order(m, chain));
  cmatrix phi(n, n);
  for (int k = 0; k < n; ++k) phi.col(chain[static_cast<std::size_t>(k)]) = in_chain.col(k);
  return {transform_kind::jacobi, std::move(phi), std::move(m), std::move(chain), std::nullopt};
}

std::vector<int> transform::last_agent_first(int n) {
  std::vector<int> order(static_cast<std::size_t>(std::max(n, 0)));
  for (int k = 0; k < n; ++k) order[static_cast<std::size_t>(k)] = k == 0 ? n - 1 : k - 1;
  return order;
}

transform transform::paper_hexagon() {
  const double h = 1.0 / std::sqrt(2.0);
  rmatrix phi(6, 6);
  // The paper's eq (phi): three pairs, a pair of pairs, the rest, the mean.
  // clang-format off
  phi << -h,    h,    0,    0,    0,    0,
          0,    0,    h,   -h,    0,    0,
          0,    0,    0,    0,    h,   -h,
       -0.5, -0.5,  0.5,  0.5,    0,    0,
       0.25, 0.25, 0.25, 0.25, -0.5, -0.5,
      1.0 / 6, 1.0 / 6, 1.0 / 6, 1.0 / 6, 1.0 / 6, 1.0 / 6;
  // clang-format on
  return {transform_kind::paper_hexagon, phi.cast<complex>(), {}, {}, std::nullopt};
}

transform transform::from_matrix(const cmatrix& phi) {
  return {transform_kind::matrix, phi, {}, {}, std::nullopt};
}

transform transform::with_weights(const cvector& weights) const {
  if (weights.size() != phi_.rows()) {
    throw precondition_error("weights", "weights must have one entry per agent: expected " +
                                            std::to_string(phi_.rows()) + ", got " +
                                            std::to_string(weights.size()));
  }
  require_finite(weights, "weights");
  for (Eigen::Index i = 0; i < weights.size(); ++i) {
    if (weights(i) == complex(0.0, 0.0)) {
      throw precondition_error("weights/" + std::to_string(i),
                               "weights must be nonzero, weights[" + std::to_string(i) + "] = 0");
    }
  }
  cvector combined = weights_ ? cvector(weights_->cwiseProduct(weights)) : weights;
  return {kind_, weights.asDiagonal() * phi_, masses_, order_, std::move(combined)};
}

void transform::require_size(const cvector& v, const char* field) const {
  if (v.size() != phi_.rows()) {
    throw precondition_error(field,
                             std::string(field) + " has " + std::to_string(v.size()) +
                                 " entries, the transform has n = " + std::to_string(phi_.rows()));
  }
}

cvector transform::apply(const cvector& z) const {
  require_size(z, "z");
  if (kind_ != transform_kind::jacobi) return phi_ * z;
  // Running weighted means along the chain: ξ_k = √μ_k (z_{o(k+1)} − mean of
  // z_{o(0)}..z_{o(k)}), o = order_. O(n).
  const std::vector<double>& m = chain_masses_;
  const Eigen::Index n = z.size();
  auto at = [&](Eigen::Index k) { return z(order_[static_cast<std::size_t>(k)]); };
  cvector xi(n);
  complex weighted_sum = 0.0;
  for (Eigen::Index k = 0; k + 1 < n; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    weighted_sum += m[ku] * at(k);
    xi(k) = jacobi_scales_[ku] * (at(k + 1) - weighted_sum / prefix_masses_[ku]);
  }
  weighted_sum += m.back() * at(n - 1);
  xi(n - 1) = weighted_sum / prefix_masses_.back();
  if (weights_) xi = weights_->cwiseProduct(xi);
  return xi;
}

cvector transform::apply_inverse(const cvector& xi_in) const {
  require_size(xi_in, "xi");
  if (kind_ != transform_kind::jacobi) return inverse_ * xi_in;
  const cvector xi = weights_ ? cvector(xi_in.cwiseQuotient(*weights_)) : xi_in;
  // Walk back from the overall mean: mean(0..k) = mean(0..k+1) − m_{k+1}/M_{k+1}·q,
  // with q = ξ_k/√μ_k = z_{k+1} − mean(0..k) (chain positions). O(n).
  const std::vector<double>& m = chain_masses_;
  const Eigen::Index n = xi.size();
  cvector z(n);
  auto at = [&](std::size_t k) -> complex& { return z(order_[k]); };
  complex mean = xi(n - 1);
  for (std::size_t k = static_cast<std::size_t>(n) - 1; k-- > 0;) {
    const complex q = xi(static_cast<Eigen::Index>(k)) / jacobi_scales_[k];
    mean -= m[k + 1] / prefix_masses_[k + 1] * q;
    at(k + 1) = mean + q;
  }
  at(0) = mean;
  return z;
}

}  // namespace formation::core
