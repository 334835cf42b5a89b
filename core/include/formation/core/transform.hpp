#pragma once
// Centroid-based transforms ξ = Φ z (MATH.md §1).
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
  // Jacobi transform with masses m_i > 0 (unit masses when empty), n ≥ 2.
  static transform jacobi(int n, const std::vector<double>& masses = {});
  // The 6-agent transform of the paper's eq (phi): pairs, pairs of pairs, mean.
  static transform paper_hexagon();
  // Any square, finite, invertible matrix, real or complex.
  static transform from_matrix(const cmatrix& phi);

  // Φ' = W Φ with W = diag(w), every w_i ≠ 0 and finite (MATH.md §1).
  [[nodiscard]] transform with_weights(const cvector& weights) const;

  [[nodiscard]] int size() const noexcept { return static_cast<int>(phi_.rows()); }
  [[nodiscard]] transform_kind kind() const noexcept { return kind_; }
  [[nodiscard]] const cmatrix& matrix() const noexcept { return phi_; }
  [[nodiscard]] const cmatrix& inverse() const noexcept { return inverse_; }
  [[nodiscard]] bool is_real() const noexcept { return real_; }
  [[nodiscard]] double condition_number() const noexcept { return condition_number_; }
  // Masses of a Jacobi transform (empty for other kinds).
  [[nodiscard]] const std::vector<double>& masses() const noexcept { return masses_; }
  // Weights applied with with_weights (empty when none).
  [[nodiscard]] const std::optional<cvector>& weights() const noexcept { return weights_; }

  // ξ = Φ z and z = Φ⁻¹ ξ.
  [[nodiscard]] cvector apply(const cvector& z) const;
  [[nodiscard]] cvector apply_inverse(const cvector& xi) const;

  // Transforms whose condition number exceeds this are refused as
  // numerically singular.
  static constexpr double max_condition_number = 1e12;

 private:
  transform(transform_kind kind, cmatrix phi, std::vector<double> masses,
            std::optional<cvector> weights);
  void require_size(const cvector& v, const char* field) const;

  transform_kind kind_;
  cmatrix phi_;
  cmatrix inverse_;
  std::vector<double> masses_;
  std::vector<double> jacobi_scales_;  // √μ_k, k = 0..n−2 (Jacobi only)
  std::vector<double> prefix_masses_;  // m_0 + … + m_k (Jacobi only)
  std::optional<cvector> weights_;
  bool real_ = true;
  double condition_number_ = 1.0;
};

}  // namespace formation::core
