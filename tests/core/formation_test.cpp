// Desired formations of docs/mathematics.md §5, checked against their definition.
#include "formation/core/formation.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <numbers>
#include <random>

#include "formation/core/transform.hpp"
#include "support/matrix_near.hpp"
#include "support/test_support.hpp"

namespace {

using namespace formation::core;

TEST(Formation, RegularPolygonHasEqualSidesAndIsCentred) {
  for (int n = 2; n <= 12; ++n) {
    const desired_formation f = desired_formation::regular_polygon(n, 2.0);
    const cvector z = f.desired(1.5).position;
    ASSERT_EQ(z.size(), n);
    EXPECT_NEAR(std::abs(z.mean()), 0.0, 1e-14);
    for (int k = 0; k < n; ++k) {
      EXPECT_NEAR(std::abs(z((k + 1) % n) - z(k)), 2.0, 1e-12) << "n = " << n << ", k = " << k;
    }
  }
}

TEST(Formation, HexagonStartsFromTheLeftLikeThePaper) {
  // the paper's basis, a·[(−1,0), (−½,√3/2), (½,√3/2), (1,0), (½,−√3/2), (−½,−√3/2)]
  const double r3 = std::sqrt(3.0) / 2.0;
  cvector expected(6);
  expected << complex(-1, 0), complex(-0.5, r3), complex(0.5, r3), complex(1, 0), complex(0.5, -r3),
      complex(-0.5, -r3);
  EXPECT_MATRIX_NEAR(desired_formation::regular_polygon(6, 1.0).basis_points(), expected, 1e-14);
}

TEST(Formation, PaperHexagonFollowsItsCentroidPath) {
  const desired_formation f = desired_formation::paper_hexagon(2.0);
  for (const double t : {0.0, 0.5, 3.0, 10.0}) {
    const formation_state s = f.desired(t);
    // centroid c(t) = t + i sin t, velocity ċ = 1 + i cos t, acceleration −i sin t
    EXPECT_NEAR(std::abs(s.position.mean() - complex(t, std::sin(t))), 0.0, 1e-12);
    EXPECT_NEAR(std::abs(s.velocity.mean() - complex(1.0, std::cos(t))), 0.0, 1e-12);
    EXPECT_NEAR(std::abs(s.acceleration.mean() - complex(0.0, -std::sin(t))), 0.0, 1e-12);
    // constant scale and rotation: every agent moves with the centroid
    for (Eigen::Index i = 0; i < 6; ++i) {
      EXPECT_NEAR(std::abs(s.velocity(i) - complex(1.0, std::cos(t))), 0.0, 1e-12);
      EXPECT_NEAR(std::abs(s.position(i) - s.position.mean()), 2.0, 1e-12);  // circumradius = side
    }
  }
}

// z_d = c + s e^{iθ}(p − p̄) written out in the test, and ż_d, z̈_d against
// central differences, for random sinusoidal s, θ and c (fixed seed).
TEST(Formation, PropertyMatchesTheDefinitionAndItsDerivatives) {
  std::mt19937_64 rng(43);
  auto u = [&](double lo, double hi) { return formation::test::uniform(rng, lo, hi); };
  for (int trial = 0; trial < 100; ++trial) {
    const int n = 2 + trial % 7;
    const cvector p = formation::test::random_cvector(rng, n);
    const time_function s = time_function::sine(u(0.5, 2), u(-1, 1), u(-2, 2), u(-3, 3));
    const time_function theta = time_function::sum(
        {time_function::linear(u(-1, 1), u(-1, 1)), time_function::sine(0, u(-1, 1), u(-2, 2), 0)});
    const time_function cx = time_function::sine(u(-1, 1), u(-2, 2), u(-2, 2), u(-3, 3));
    const time_function cy = time_function::linear(u(-1, 1), u(-2, 2));
    const desired_formation f(p, s, theta, cx, cy);
    const double t = u(-3, 3);
    const cvector expected =
        (s.value(t) * std::polar(1.0, theta.value(t)) * (p.array() - p.mean())).matrix().array() +
        complex(cx.value(t), cy.value(t));
    const formation_state st = f.desired(t);
    EXPECT_MATRIX_NEAR(st.position, expected, 1e-12);
    const double h = 1e-4;
    const cvector plus = f.desired(t + h).position;
    const cvector minus = f.desired(t - h).position;
    EXPECT_MATRIX_NEAR(st.velocity, cvector((plus - minus) / (2 * h)), 1e-6);
    EXPECT_MATRIX_NEAR(st.acceleration, cvector((plus - 2.0 * st.position + minus) / (h * h)),
                       1e-4);
  }
}

TEST(Formation, DesiredJacobiCentroidIsTheFormationCentroid) {
  // ξ_d = Φ z_d: for unit-mass Jacobi the last coordinate is the mean, i.e. c(t)
  const desired_formation f = desired_formation::paper_hexagon(2.0);
  const transform phi = transform::jacobi(6);
  const cvector xi = phi.apply(f.desired(2.0).position);
  EXPECT_NEAR(std::abs(xi(5) - complex(2.0, std::sin(2.0))), 0.0, 1e-12);
}

TEST(Formation, BadInputIsAPreconditionError) {
  EXPECT_EQ(formation::test::catch_precondition([] {
              (void)desired_formation::regular_polygon(1, 1.0);
            }).field,
            "n");
  EXPECT_EQ(formation::test::catch_precondition([] {
              (void)desired_formation::regular_polygon(5, -1.0);
            }).field,
            "side");
  cvector one(1);
  one << complex(1, 1);
  EXPECT_EQ(formation::test::catch_precondition([&] {
              (void)desired_formation(one, time_function::constant(1), {}, {}, {});
            }).field,
            "points");
  cvector bad(3);
  bad << complex(0, 0), complex(std::nan(""), 0), complex(1, 1);
  EXPECT_TRUE(formation::test::catch_precondition([&] {
                (void)desired_formation(bad, time_function::constant(1), {}, {}, {});
              }).thrown);
}

}  // namespace
