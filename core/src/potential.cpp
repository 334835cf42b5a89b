#include "formation/core/potential.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "formation/core/error.hpp"

namespace formation::core {
namespace {

// p_ij of docs/mathematics.md §4 for r² < d² < R².
inline double ring_weight(double d2, double r2, double big_r2) {
  const double gap = d2 - r2;
  return 4.0 * (big_r2 - r2) * (d2 - big_r2) / (gap * gap * gap);
}

}  // namespace

avoidance_radii::avoidance_radii(double detection, double avoidance)
    : detection_(detection), avoidance_(avoidance) {
  if (!std::isfinite(detection) || !std::isfinite(avoidance)) {
    throw precondition_error("radii", "detection and avoidance radii must be finite");
  }
  if (!(avoidance > 0.0)) {
    throw precondition_error("avoidance", "avoidance radius r must be > 0");
  }
  if (!(detection > avoidance)) {
    throw precondition_error("detection", "detection radius R must exceed the avoidance radius r");
  }
}

double pair_potential(double distance_squared, const avoidance_radii& radii) {
  const double r2 = radii.avoidance() * radii.avoidance();
  const double big_r2 = radii.detection() * radii.detection();
  if (distance_squared <= r2) return std::numeric_limits<double>::infinity();
  if (distance_squared >= big_r2) return 0.0;
  const double q = (distance_squared - big_r2) / (distance_squared - r2);
  return q * q;
}

double pair_weight(double distance_squared, const avoidance_radii& radii) {
  const double r2 = radii.avoidance() * radii.avoidance();
  const double big_r2 = radii.detection() * radii.detection();
  if (distance_squared <= r2 || distance_squared >= big_r2) return 0.0;
  return ring_weight(distance_squared, r2, big_r2);
}

potential_report potential_matrix(const cvector& z, const avoidance_radii& radii) {
  require_finite(z, "z");
  const Eigen::Index n = z.size();
  const double r = radii.avoidance();
  potential_report out;
  out.p_z = rmatrix::Zero(n, n);
  out.min_distance = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = i + 1; j < n; ++j) {
      const double d2 = std::norm(z(i) - z(j));
      out.min_distance = std::min(out.min_distance, std::sqrt(d2));
      if (d2 <= r * r) {
        out.collisions.push_back({static_cast<int>(i), static_cast<int>(j), std::sqrt(d2)});
      }
      const double p = pair_weight(d2, radii);
      out.p_z(i, j) = out.p_z(j, i) = -p;
      out.p_z(i, i) += p;
      out.p_z(j, j) += p;
    }
  }
  out.input = -(out.p_z.cast<complex>() * z);
  return out;
}

void add_avoidance_input(const cvector& z, const avoidance_radii& radii, neighbour_grid& grid,
                         Eigen::Ref<cvector> u, std::vector<colliding_pair>* collisions) {
  if (u.size() != z.size()) {
    throw precondition_error("u", "the input vector must have one entry per agent");
  }
  const double r2 = radii.avoidance() * radii.avoidance();
  const double big_r2 = radii.detection() * radii.detection();
  // Cells of side R: every interacting pair (d < R) is visited exactly once.
  grid.build(z, radii.detection());
  grid.for_each_close_pair([&](int i, int j, complex diff, double d2) {
    if (d2 <= r2) {
      if (collisions != nullptr)
        collisions->push_back({std::min(i, j), std::max(i, j), std::sqrt(d2)});
      return;  // the paper's p = 0 inside r: counted, not integrated
    }
    const double p = ring_weight(d2, r2, big_r2);
    u(i) -= p * diff;
    u(j) += p * diff;
  });
}

cvector avoidance_input(const cvector& z, const avoidance_radii& radii,
                        std::vector<colliding_pair>* collisions) {
  neighbour_grid grid;
  cvector u = cvector::Zero(z.size());
  add_avoidance_input(z, radii, grid, u, collisions);
  return u;
}

transformed_potential transform_potential(const transform& phi, const potential_report& in_z) {
  if (in_z.p_z.rows() != phi.size()) {
    throw precondition_error("positions",
                             "the configuration has " + std::to_string(in_z.p_z.rows()) +
                                 " agents, the transform n = " + std::to_string(phi.size()));
  }
  transformed_potential out;
  out.p_xi = phi.matrix() * in_z.p_z.cast<complex>() * phi.inverse();
  out.input = phi.apply(in_z.input);
  return out;
}

}  // namespace formation::core
