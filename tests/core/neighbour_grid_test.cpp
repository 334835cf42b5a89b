// The fixed-radius pair search behind the avoidance term and the distance
// checks: every close pair exactly once, whatever the spread of the swarm,
// compared with the obvious O(n²) loop.
#include "formation/core/neighbour_grid.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <utility>

#include "support/test_support.hpp"

namespace {

using namespace formation::core;
using formation::test::catch_precondition;
using formation::test::uniform;

using pair_counts = std::map<std::pair<int, int>, int>;

pair_counts brute_pairs(const cvector& z, double radius) {
  pair_counts out;
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    for (Eigen::Index j = i + 1; j < z.size(); ++j) {
      if (std::abs(z(i) - z(j)) < radius) out[{static_cast<int>(i), static_cast<int>(j)}] = 1;
    }
  }
  return out;
}

pair_counts grid_pairs(const cvector& z, double radius, neighbour_grid& grid) {
  pair_counts out;
  grid.build(z, radius);
  grid.for_each_close_pair([&](int i, int j, complex diff, double d2) {
    EXPECT_NEAR(std::abs(diff - (z(i) - z(j))), 0.0, 1e-12);
    EXPECT_NEAR(d2, std::norm(z(i) - z(j)), 1e-9 * (1.0 + d2));
    ++out[{std::min(i, j), std::max(i, j)}];
  });
  return out;
}

// Uniform discs, tight clusters far apart (a dense grid over their bounding
// box would be huge), negative coordinates, coincident agents.
cvector random_swarm(std::mt19937_64& rng, int n, int kind) {
  cvector z(n);
  for (int i = 0; i < n; ++i) {
    switch (kind) {
      case 0:
        z(i) = complex(uniform(rng, -5, 5), uniform(rng, -5, 5));
        break;
      case 1:
        z(i) = complex(uniform(rng, -1, 1) + (i % 2 ? 1e6 : -3e5), uniform(rng, -1, 1));
        break;
      case 2:
        z(i) = complex(std::round(uniform(rng, -3, 3)), std::round(uniform(rng, -3, 3)));
        break;
      default:
        z(i) = complex(uniform(rng, -40, 40), uniform(rng, -0.5, 0.5));
        break;
    }
  }
  return z;
}

TEST(NeighbourGrid, PropertyVisitsEveryClosePairExactlyOnce) {
  std::mt19937_64 rng(2024);
  neighbour_grid grid;  // reused across builds, as the integrator does
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 1 + static_cast<int>(uniform(rng, 0, 300));
    const int kind = trial % 4;
    const cvector z = random_swarm(rng, n, kind);
    const double radius = uniform(rng, 0.05, 3.0);
    const pair_counts want = brute_pairs(z, radius);
    const pair_counts got = grid_pairs(z, radius, grid);
    ASSERT_EQ(got, want) << "trial " << trial << ", n = " << n << ", kind " << kind << ", radius "
                         << radius;
  }
}

TEST(NeighbourGrid, PropertyMinPairDistanceIsExact) {
  std::mt19937_64 rng(77);
  neighbour_grid grid;
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 2 + static_cast<int>(uniform(rng, 0, 200));
    const cvector z = random_swarm(rng, n, trial % 4);
    double want = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < n; ++i) {
      for (Eigen::Index j = i + 1; j < n; ++j) want = std::min(want, std::abs(z(i) - z(j)));
    }
    // a first cell far below and far above the answer
    for (const double first : {1e-6, 0.3, 1e3}) {
      EXPECT_DOUBLE_EQ(min_pair_distance(z, first, grid), want) << "trial " << trial;
    }
  }
  EXPECT_EQ(min_pair_distance(cvector::Zero(1), 1.0, grid),
            std::numeric_limits<double>::infinity());
}

TEST(NeighbourGrid, DivergedSwarmsAreStillExact) {
  // cell coordinates far outside int64 are clamped, not overflowed
  cvector z(4);
  z << complex(1e300, 0), complex(1e300, 0.5), complex(-1e300, 1e300), complex(0, 0);
  neighbour_grid grid;
  const pair_counts got = grid_pairs(z, 1.0, grid);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got.begin()->first, std::make_pair(0, 1));
}

TEST(NeighbourGrid, BadInputIsAPreconditionError) {
  neighbour_grid grid;
  EXPECT_EQ(catch_precondition([&] { grid.build(cvector::Zero(3), 0.0); }).field, "cell_size");
  EXPECT_EQ(catch_precondition([&] { grid.build(cvector::Zero(3), NAN); }).field, "cell_size");
  cvector z = cvector::Zero(3);
  z(1) = complex(NAN, 0.0);
  EXPECT_TRUE(catch_precondition([&] { grid.build(z, 1.0); }).thrown);
}

}  // namespace
