// Closed-loop vector fields (docs/mathematics.md §2, §6): the z/ξ identity
// Φ f_z(t, z) = f_ξ(t, Φz), the gains, and the error dynamics.
#include "formation/core/dynamics.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "support/matrix_near.hpp"
#include "support/test_support.hpp"

namespace {

using namespace formation::core;

std::vector<transform> transforms_for_6(std::mt19937_64& rng) {
  cmatrix dense = formation::test::random_cmatrix(rng, 6, 6);
  dense.diagonal().array() += 3.0;  // comfortably invertible
  return {transform::jacobi(6), transform::jacobi(6, {1, 2, 3, 1, 2, 3}),
          transform::paper_hexagon(), transform::from_matrix(dense),
          transform::jacobi(6).with_weights(formation::test::random_cvector(rng, 6))};
}

TEST(Dynamics, PropertyFieldsAgreeAcrossDomains) {
  std::mt19937_64 rng(67);
  const desired_formation want = desired_formation::paper_hexagon(2.0);
  for (const transform& phi : transforms_for_6(rng)) {
    for (const bool avoid : {false, true}) {
      for (const bool second_order : {false, true}) {
        std::optional<avoidance_radii> radii;
        if (avoid) radii.emplace(1.0, 0.4);
        std::optional<cvector> d2;
        if (second_order) d2 = formation::test::random_cvector(rng, 6);
        const formation_dynamics dyn(phi, formation::test::random_cvector(rng, 6), want, radii, d2);
        for (int trial = 0; trial < 10; ++trial) {
          const double t = formation::test::uniform(rng, 0.0, 10.0);
          // agents near their targets, some within R of each other
          cvector z = want.desired(t).position + 0.5 * formation::test::random_cvector(rng, 6);
          cvector state_z = z;
          cvector state_xi = phi.apply(z);
          if (second_order) {
            const cvector v = formation::test::random_cvector(rng, 6);
            state_z = cvector(12);
            state_z << z, v;
            state_xi = cvector(12);
            state_xi << phi.apply(z), phi.apply(v);
          }
          const cvector fz = dyn.field_z(t, state_z);
          const cvector fxi = dyn.field_xi(t, state_xi);
          cvector mapped = phi.matrix() * fz.head(6);
          if (second_order) {
            mapped = cvector(12);
            mapped << phi.matrix() * fz.head(6), phi.matrix() * fz.tail(6);
          }
          EXPECT_MATRIX_NEAR(fxi, mapped, 1e-9 * (1.0 + fz.norm()))
              << "avoid " << avoid << ", double " << second_order;
        }
      }
    }
  }
}

TEST(Dynamics, GainsAreTheDocumentedMatrices) {
  std::mt19937_64 rng(71);
  for (const transform& phi : transforms_for_6(rng)) {
    const cvector d = formation::test::random_cvector(rng, 6);
    const formation_dynamics dyn(phi, d, desired_formation::regular_polygon(6, 1.0));
    const cmatrix k_z = phi.inverse() * d.asDiagonal();
    EXPECT_MATRIX_NEAR(dyn.gain_z(), k_z, 1e-12);
    // K_ξ = Φ K_z Φ⁻¹ = D Φ⁻¹
    EXPECT_MATRIX_NEAR(dyn.gain_xi(), cmatrix(phi.matrix() * k_z * phi.inverse()), 1e-9);
    const cvector e = formation::test::random_cvector(rng, 6);
    EXPECT_MATRIX_NEAR(dyn.apply_gain_z(e), cvector(k_z * e), 1e-12);
    EXPECT_MATRIX_NEAR(dyn.apply_gain_xi(e), cvector(dyn.gain_xi() * e), 1e-12);
  }
}

TEST(Dynamics, WithoutAvoidanceTheErrorIsLinear) {
  std::mt19937_64 rng(73);
  const transform phi = transform::jacobi(6);
  const cvector d = formation::test::random_cvector(rng, 6);
  const desired_formation want = desired_formation::paper_hexagon(2.0);
  const formation_dynamics dyn(phi, d, want);
  const double t = 1.25;
  const formation_state s = want.desired(t);
  // on the desired trajectory the agents move exactly with it
  EXPECT_MATRIX_NEAR(dyn.field_z(t, s.position), s.velocity, 1e-12);
  // ė = −K_z e
  const cvector e = formation::test::random_cvector(rng, 6);
  EXPECT_MATRIX_NEAR(cvector(dyn.field_z(t, cvector(s.position + e)) - s.velocity),
                     cvector(-(phi.inverse() * d.asDiagonal() * e)), 1e-12);
}

TEST(Dynamics, SizesAreChecked) {
  const transform phi = transform::jacobi(6);
  const desired_formation hexagon = desired_formation::regular_polygon(6, 1.0);
  EXPECT_EQ(formation::test::catch_precondition([&] {
              (void)formation_dynamics(phi, cvector::Ones(5), hexagon);
            }).field,
            "d");
  EXPECT_EQ(formation::test::catch_precondition([&] {
              (void)formation_dynamics(phi, cvector::Ones(6),
                                       desired_formation::regular_polygon(5, 1.0));
            }).field,
            "formation");
  const formation_dynamics dyn(phi, cvector::Ones(6), hexagon);
  EXPECT_EQ(
      formation::test::catch_precondition([&] { (void)dyn.field_z(0.0, cvector::Ones(7)); }).field,
      "state");
  EXPECT_EQ(formation::test::catch_precondition([&] {
              (void)dyn.apply_gain_z(cvector::Ones(6), true);
            }).field,
            "d2");
}

}  // namespace
