#pragma once
// Pairwise collision avoidance (docs/mathematics.md §4): the potential
//   v_ij = (min{0, (d² − R²)/(d² − r²)})²,   d = |z_i − z_j|,
// its gradient p_ij (z_i − z_j) with
//   p_ij = 4 (R² − r²)(d² − R²) / (d² − r²)³  for r < d < R,  0 for d ≥ R,
// and the repulsive input u_a,i = −Σ_j p_ij (z_i − z_j) = −[P_z(z) z]_i.
#include <vector>

#include "formation/core/linalg.hpp"
#include "formation/core/neighbour_grid.hpp"
#include "formation/core/transform.hpp"

namespace formation::core {

// Detection radius R > avoidance radius r > 0, both finite (checked).
class avoidance_radii {
 public:
  avoidance_radii(double detection, double avoidance);
  [[nodiscard]] double detection() const noexcept { return detection_; }
  [[nodiscard]] double avoidance() const noexcept { return avoidance_; }

 private:
  double detection_;
  double avoidance_;
};

// v_ij for a squared distance d² > r² (0 from R on); +∞ at or inside r.
[[nodiscard]] double pair_potential(double distance_squared, const avoidance_radii& radii);
// p_ij for d² > r² (negative on (r, R), 0 from R on). At or inside r the
// paper's 0 is returned: such a pair is a collision, which callers count
// (see potential_report) instead of integrating through it.
[[nodiscard]] double pair_weight(double distance_squared, const avoidance_radii& radii);

struct colliding_pair {
  int i = 0;
  int j = 0;
  double distance = 0.0;
};

// The matrix of potential and what it does at one configuration z.
struct potential_report {
  rmatrix p_z;                             // weighted Laplacian: [P]_ii = Σ p_ij, [P]_ij = −p_ij
  cvector input;                           // u_a = −P_z z
  std::vector<colliding_pair> collisions;  // pairs with d ≤ r (weight 0 there)
  double min_distance = 0.0;               // min_{i<j} |z_i − z_j|
};

// Dense reference, O(n²): every pair.
[[nodiscard]] potential_report potential_matrix(const cvector& z, const avoidance_radii& radii);

// u_a = −P_z(z) z through a uniform grid of cell size R: only pairs in
// neighbouring cells are visited, O(n) for a swarm of bounded density.
// Collisions (d ≤ r) are appended to `collisions` when it is not null.
[[nodiscard]] cvector avoidance_input(const cvector& z, const avoidance_radii& radii,
                                      std::vector<colliding_pair>* collisions = nullptr);
// u += u_a(z), reusing the grid's buffers: the simulation's hot path.
void add_avoidance_input(const cvector& z, const avoidance_radii& radii, neighbour_grid& grid,
                         Eigen::Ref<cvector> u, std::vector<colliding_pair>* collisions = nullptr);

// The transformed domain (docs/mathematics.md §4): P_ξ = Φ P_z Φ⁻¹ and
// u_ξa = −Φ P_z(Φ⁻¹ξ) Φ⁻¹ ξ = Φ u_a(z).
struct transformed_potential {
  cmatrix p_xi;
  cvector input;
};
[[nodiscard]] transformed_potential transform_potential(const transform& phi,
                                                        const potential_report& in_z);

}  // namespace formation::core
