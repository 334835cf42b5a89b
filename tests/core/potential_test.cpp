// Collision avoidance of docs/mathematics.md §4: the corrected potential, its gradient,
// the repulsive sign, the Laplacian structure, the grid search and the ξ domain.
#include "formation/core/potential.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "support/matrix_near.hpp"
#include "support/test_support.hpp"

namespace {

using namespace formation::core;

// v_ij written out from docs/mathematics.md §4, in the test.
double v(double d2, double big_r, double r) {
  if (d2 >= big_r * big_r) return 0.0;
  const double q = (d2 - big_r * big_r) / (d2 - r * r);
  return q * q;
}

TEST(Potential, WeightIsNegativeInsideTheRingAndZeroOutside) {
  const avoidance_radii radii(1.0, 0.4);
  for (double d = 0.41; d < 1.0; d += 0.01) EXPECT_LT(pair_weight(d * d, radii), 0.0) << d;
  EXPECT_EQ(pair_weight(1.0, radii), 0.0);
  EXPECT_EQ(pair_weight(4.0, radii), 0.0);
  EXPECT_EQ(pair_potential(0.16, radii), std::numeric_limits<double>::infinity());
  EXPECT_NEAR(pair_potential(0.25, radii), v(0.25, 1.0, 0.4), 1e-15);
}

// ∇_i v_ij = p_ij (z_i − z_j): central differences of v in x_i and y_i.
TEST(Potential, PropertyWeightIsTheGradientOfThePotential) {
  std::mt19937_64 rng(47);
  const avoidance_radii radii(1.0, 0.4);
  for (int trial = 0; trial < 200; ++trial) {
    const double d = formation::test::uniform(rng, 0.45, 0.98);
    const complex diff = std::polar(d, formation::test::uniform(rng, -3.14, 3.14));
    const double h = 1e-6;
    auto at = [&](complex zi) { return v(std::norm(zi), 1.0, 0.4); };
    const complex numeric((at(diff + h) - at(diff - h)) / (2 * h),
                          (at(diff + complex(0, h)) - at(diff - complex(0, h))) / (2 * h));
    const complex exact = pair_weight(std::norm(diff), radii) * diff;
    EXPECT_NEAR(std::abs(numeric - exact), 0.0, 1e-5 * (1.0 + std::abs(exact))) << "d = " << d;
  }
}

TEST(Potential, AvoidanceInputIsRepulsive) {
  // The paper's signs make this attractive; u_a = −Σ p_ij (z_i − z_j) of
  // docs/mathematics.md §4 pushes apart.
  const avoidance_radii radii(1.0, 0.4);
  cvector z(2);
  z << complex(0, 0), complex(0.6, 0.2);
  const potential_report rep = potential_matrix(z, radii);
  const complex away = z(0) - z(1);
  EXPECT_GT((std::conj(away) * rep.input(0)).real(), 0.0);
  EXPECT_GT((std::conj(-away) * rep.input(1)).real(), 0.0);
  EXPECT_NEAR(std::abs(rep.input(0) + rep.input(1)), 0.0, 1e-15);  // equal and opposite
}

TEST(Potential, MatrixOfPotentialIsASymmetricLaplacian) {
  std::mt19937_64 rng(53);
  const avoidance_radii radii(1.0, 0.2);
  cvector z(12);
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    z(i) = complex(formation::test::uniform(rng, 0, 2), formation::test::uniform(rng, 0, 2));
  }
  const potential_report rep = potential_matrix(z, radii);
  EXPECT_MATRIX_NEAR(rep.p_z, rmatrix(rep.p_z.transpose()), 0.0);
  EXPECT_LT(rep.p_z.rowwise().sum().cwiseAbs().maxCoeff(), 1e-9 * (1.0 + rep.p_z.norm()));
  // translation invariance: P_z 1 = 0, so shifting every agent changes nothing
  const cvector shifted = (z.array() + complex(5.0, -3.0)).matrix();
  EXPECT_MATRIX_NEAR(potential_matrix(shifted, radii).input, rep.input,
                     1e-12 * (1.0 + rep.input.norm()));
}

TEST(Potential, CollisionsAreCountedNotIntegrated) {
  const avoidance_radii radii(1.0, 0.4);
  cvector z(3);
  z << complex(0, 0), complex(0.3, 0), complex(5, 5);
  const potential_report rep = potential_matrix(z, radii);
  ASSERT_EQ(rep.collisions.size(), 1u);
  EXPECT_EQ(rep.collisions[0].i, 0);
  EXPECT_EQ(rep.collisions[0].j, 1);
  EXPECT_NEAR(rep.min_distance, 0.3, 1e-15);
  std::vector<colliding_pair> from_grid;
  (void)avoidance_input(z, radii, &from_grid);
  EXPECT_EQ(from_grid.size(), 1u);
}

// The grid search visits only neighbouring cells; it must equal the dense sum.
TEST(Potential, PropertyGridSearchEqualsTheDenseSum) {
  std::mt19937_64 rng(59);
  for (int trial = 0; trial < 30; ++trial) {
    const avoidance_radii radii(formation::test::uniform(rng, 0.5, 2.0), 0.1);
    const Eigen::Index n = 5 + trial * 7;
    const double side = std::sqrt(static_cast<double>(n)) * 0.8;
    cvector z(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      z(i) = complex(formation::test::uniform(rng, -side, side),
                     formation::test::uniform(rng, -side, side));
    }
    const cvector dense = potential_matrix(z, radii).input;
    EXPECT_MATRIX_NEAR(avoidance_input(z, radii), dense, 1e-9 * (1.0 + dense.norm()))
        << "trial " << trial;
  }
}

// docs/mathematics.md §4/§6: u_ξa = −Φ P_z(Φ⁻¹ξ) Φ⁻¹ ξ equals Φ u_a(z), and P_ξ = Φ P_z Φ⁻¹.
TEST(Potential, TransformedDomainMapsTheSameInput) {
  std::mt19937_64 rng(61);
  const avoidance_radii radii(1.0, 0.3);
  const transform phi = transform::paper_hexagon();
  cvector z(6);
  for (Eigen::Index i = 0; i < 6; ++i) {
    z(i) = complex(formation::test::uniform(rng, 0, 1.5), formation::test::uniform(rng, 0, 1.5));
  }
  const potential_report rep = potential_matrix(z, radii);
  const transformed_potential xi = transform_potential(phi, rep);
  const cvector xi_state = phi.apply(z);
  EXPECT_MATRIX_NEAR(xi.input, cvector(-(xi.p_xi * xi_state)), 1e-9);
  EXPECT_MATRIX_NEAR(xi.input, cvector(phi.matrix() * rep.input), 1e-12);
}

// Each refusal names the constructor's own parameter (the API maps it to
// its JSON field).
TEST(Potential, RadiiAreCheckedAndTheRefusalNamesTheParameter) {
  using formation::test::catch_precondition;
  EXPECT_EQ(catch_precondition([] { (void)avoidance_radii(0.4, 0.4); }).field, "detection");
  EXPECT_EQ(catch_precondition([] { (void)avoidance_radii(1.0, 0.0); }).field, "avoidance");
  EXPECT_EQ(catch_precondition([] { (void)avoidance_radii(1.0, -1.0); }).field, "avoidance");
  EXPECT_EQ(catch_precondition([] { (void)avoidance_radii(std::nan(""), 0.1); }).field, "radii");
}

}  // namespace
