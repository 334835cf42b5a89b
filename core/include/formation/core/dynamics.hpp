#pragma once
// Closed-loop vector fields in the agent domain z and the transformed domain
// ξ = Φz (docs/mathematics.md §2, §4, §6). Their exact identity Φ f_z(t, z) = f_ξ(t, Φz)
// is what makes simulating in either domain equivalent.
#include <optional>
#include <vector>

#include "formation/core/formation.hpp"
#include "formation/core/potential.hpp"
#include "formation/core/transform.hpp"

namespace formation::core {

class formation_dynamics {
 public:
  // Single integrator with gain K_z = Φ⁻¹D; double integrator when d2 is
  // given (K_p = Φ⁻¹D₁, K_v = Φ⁻¹D₂). Avoidance when radii are given.
  // With a pairing σ (pairing.hpp; the identity when empty) coordinate k is
  // driven by agent σ[k]'s error: K_z = Φ⁻¹DP and K_ξ = DPΦ⁻¹, (Pe)_k = e_{σ(k)}.
  formation_dynamics(transform phi, cvector d, desired_formation desired,
                     std::optional<avoidance_radii> radii = std::nullopt,
                     std::optional<cvector> d2 = std::nullopt, std::vector<int> pairing = {});

  [[nodiscard]] int size() const noexcept { return phi_.size(); }
  [[nodiscard]] bool is_double() const noexcept { return d2_.has_value(); }
  [[nodiscard]] const transform& phi() const noexcept { return phi_; }
  [[nodiscard]] const desired_formation& desired() const noexcept { return desired_; }
  [[nodiscard]] const cvector& d() const noexcept { return d_; }
  [[nodiscard]] const std::optional<cvector>& d2() const noexcept { return d2_; }
  // σ: the agent whose error drives each coordinate (the identity unless given).
  [[nodiscard]] const std::vector<int>& pairing() const noexcept { return pairing_; }
  // R and r when avoidance is on.
  [[nodiscard]] const std::optional<avoidance_radii>& radii() const noexcept { return radii_; }

  // K_z e = Φ⁻¹(D P e) and K_ξ e = D P(Φ⁻¹ e): O(n) for a Jacobi transform.
  [[nodiscard]] cvector apply_gain_z(const cvector& e, bool velocity_gain = false) const;
  [[nodiscard]] cvector apply_gain_xi(const cvector& e, bool velocity_gain = false) const;
  // The dense gains, for inspection: K_z = Φ⁻¹DP and K_ξ = DPΦ⁻¹ (K_v's with D₂).
  [[nodiscard]] cmatrix gain_z(bool velocity_gain = false) const;
  [[nodiscard]] cmatrix gain_xi(bool velocity_gain = false) const;

  // Single integrator: ż = −K_z(z − z_d) + ż_d + u_a(z);
  // ξ̇ = −K_ξ(ξ − ξ_d) + ξ̇_d + Φ u_a(Φ⁻¹ξ).
  // Double integrator, state [position; velocity] (2n entries):
  // z̈ = −K_p(z − z_d) − K_v(ż − ż_d) + z̈_d + u_a(z), and the same through Φ.
  // Avoidance enters the double integrator as an acceleration (a design
  // choice: docs/mathematics.md §4 states it for single integrators).
  [[nodiscard]] cvector field_z(double t, const cvector& state) const;
  [[nodiscard]] cvector field_xi(double t, const cvector& state) const;
  // The same, reusing the caller's grid buffers for the avoidance term (the
  // integrator's hot path; one grid per thread).
  [[nodiscard]] cvector field_z(double t, const cvector& state, neighbour_grid& grid) const;
  [[nodiscard]] cvector field_xi(double t, const cvector& state, neighbour_grid& grid) const;

 private:
  [[nodiscard]] const cvector& gain_diagonal(bool velocity_gain) const;
  // acc += u_a(z) when avoidance is on.
  void add_avoidance(const cvector& z, neighbour_grid& grid, Eigen::Ref<cvector> acc) const;

  transform phi_;
  cvector d_;
  std::optional<cvector> d2_;
  desired_formation desired_;
  std::optional<avoidance_radii> radii_;
  std::vector<int> pairing_;
  bool paired_ = false;  // pairing_ is not the identity
};

}  // namespace formation::core
