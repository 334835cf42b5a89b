#include "formation/core/potential.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "formation/core/error.hpp"

namespace formation::core {

avoidance_radii::avoidance_radii(double detection, double avoidance)
    : detection_(detection), avoidance_(avoidance) {
  if (!std::isfinite(detection) || !std::isfinite(avoidance)) {
    throw precondition_error("avoidance", "detection and avoidance radii must be finite");
  }
  if (!(avoidance > 0.0)) {
    throw precondition_error("avoidance/avoidance_radius", "avoidance radius r must be > 0");
  }
  if (!(detection > avoidance)) {
    throw precondition_error("avoidance/detection_radius",
                             "detection radius R must exceed the avoidance radius r");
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
  const double gap = distance_squared - r2;
  return 4.0 * (big_r2 - r2) * (distance_squared - big_r2) / (gap * gap * gap);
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

cvector avoidance_input(const cvector& z, const avoidance_radii& radii,
                        std::vector<colliding_pair>* collisions) {
  require_finite(z, "z");
  const Eigen::Index n = z.size();
  const double cell = radii.detection();
  const double r2 = radii.avoidance() * radii.avoidance();
  // Bucket the agents by cell; a pair within R lies in the same or an
  // adjacent cell, so each agent looks at 9 cells.
  auto key = [](long long x, long long y) { return (x * 73856093LL) ^ (y * 19349663LL); };
  std::unordered_map<long long, std::vector<Eigen::Index>> cells;
  cells.reserve(static_cast<std::size_t>(n));
  std::vector<std::pair<long long, long long>> where(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto cx = static_cast<long long>(std::floor(z(i).real() / cell));
    const auto cy = static_cast<long long>(std::floor(z(i).imag() / cell));
    where[static_cast<std::size_t>(i)] = {cx, cy};
    cells[key(cx, cy)].push_back(i);
  }
  cvector u = cvector::Zero(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto [cx, cy] = where[static_cast<std::size_t>(i)];
    for (long long dx = -1; dx <= 1; ++dx) {
      for (long long dy = -1; dy <= 1; ++dy) {
        const auto found = cells.find(key(cx + dx, cy + dy));
        if (found == cells.end()) continue;
        for (const Eigen::Index j : found->second) {
          if (j <= i) continue;  // each pair once
          const auto [jx, jy] = where[static_cast<std::size_t>(j)];
          if (jx != cx + dx || jy != cy + dy) continue;  // a hash collision, not a neighbour
          const complex diff = z(i) - z(j);
          const double d2 = std::norm(diff);
          if (d2 <= r2 && collisions != nullptr) {
            collisions->push_back({static_cast<int>(i), static_cast<int>(j), std::sqrt(d2)});
          }
          const double p = pair_weight(d2, radii);
          if (p == 0.0) continue;
          u(i) -= p * diff;
          u(j) += p * diff;
        }
      }
    }
  }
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
