#pragma once
// Centroid-based transforms ξ = Φ z (docs/mathematics.md §1).
#include <optional>
#include <vector>

#include "formation/core/linalg.hpp"

namespace formation::core {

enum class transform_kind { jacobi, paper_hexagon, matrix };

// An invertible n×n transform, validated on construction. Jacobi transforms
// keep their structure, so apply/apply_inverse cost O(n) for them; every
// other transform uses the dense Φ and Φ⁻¹.
class transform {
 public:
  // Jacobi transform with masses m_i > 0 of agent i (unit masses when
  // empty), n ≥ 2, over the agents in chain order `order` (a permutation of
  // 0..n−1; 0, 1, …, n−1 when empty): ξ_k = √μ_k (z_{order[k+1]} − weighted
  // mean of z_{order[0..k]}), ξ_{n−1} the weighted mean (docs/mathematics.md §1).
  //
  // The order matters to the stabilizer: K_ξ = DΦ⁻¹ drives ξ_k by the error
  // of agent k. In the natural order ξ_k introduces agent k+1, the pairing
  // is off by one and DΦ⁻¹ is upper Hessenberg with large subdiagonal — the
  // hard case. Starting the chain with the last agent, order = (n−1, 0, 1,
  // …, n−2), ξ_k introduces agent k itself: Φ⁻¹ is upper triangular but for
  // its last row, and D = diag(1, …, 1, ε) stabilizes it (see
  // stabilizer.hpp); the same agents, a better pairing.
  static transform jacobi(int n, const std::vector<double>& masses = {},
                          const std::vector<int>& order = {});
  // The chain order (n−1, 0, 1, …, n−2) described above.
  static std::vector<int> last_agent_first(int n);
  // The 6-agent transform of the paper's eq (phi): pairs, pairs of pairs, mean.
  static transform paper_hexagon();
  // Any square, finite, invertible matrix, real or complex.
  static transform from_matrix(const cmatrix& phi);

  // Φ' = W Φ with W = diag(w), every w_i ≠ 0 and finite (docs/mathematics.md §1).
  [[nodiscard]] transform with_weights(const cvector& weights) const;

  [[nodiscard]] int size() const noexcept { return static_cast<int>(phi_.rows()); }
  [[nodiscard]] transform_kind kind() const noexcept { return kind_; }
  [[nodiscard]] const cmatrix& matrix() const noexcept { return phi_; }
  [[nodiscard]] const cmatrix& inverse() const noexcept { return inverse_; }
  [[nodiscard]] bool is_real() const noexcept { return real_; }
  [[nodiscard]] double condition_number() const noexcept { return condition_number_; }
  // Masses of a Jacobi transform, by agent (empty for other kinds).
  [[nodiscard]] const std::vector<double>& masses() const noexcept { return masses_; }
  // Chain order of a Jacobi transform (0..n−1 unless given; empty for other kinds).
  [[nodiscard]] const std::vector<int>& order() const noexcept { return order_; }
  // Weights applied with with_weights (empty when none).
  [[nodiscard]] const std::optional<cvector>& weights() const noexcept { return weights_; }

  // ξ = Φ z and z = Φ⁻¹ ξ.
  [[nodiscard]] cvector apply(const cvector& z) const;
  [[nodiscard]] cvector apply_inverse(const cvector& xi) const;

  // Transforms whose condition number exceeds this are refused as
  // numerically singular.
  static constexpr double max_condition_number = 1e12;

 private:
  transform(transform_kind kind, cmatrix phi, std::vector<double> masses, std::vector<int> order,
            std::optional<cvector> weights);
  void require_size(const cvector& v, const char* field) const;

  transform_kind kind_;
  cmatrix phi_;
  cmatrix inverse_;
  std::vector<double> masses_;
  std::vector<int> order_;             // chain order (Jacobi only)
  std::vector<double> chain_masses_;   // m_{order[k]} (Jacobi only)
  std::vector<double> jacobi_scales_;  // √μ_k, k = 0..n−2 (Jacobi only)
  std::vector<double> prefix_masses_;  // chain_masses_[0] + … + chain_masses_[k] (Jacobi only)
  std::optional<cvector> weights_;
  bool real_ = true;
  double condition_number_ = 1.0;
};

}  // namespace formation::core
