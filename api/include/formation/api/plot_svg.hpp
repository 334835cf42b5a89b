#pragma once
// GET /api/v1/simulations/{id}/plot.svg: a stored run drawn as a
// self-contained SVG: the agents' paths with start and end markers, the
// desired formation at the last sample, and two small panels over time, the
// formation error ‖z − z_d‖ (log scale) and the minimum pair distance
// against the avoidance radius r (and R).
//
// The paths' group draws in world coordinates (an SVG transform maps them
// to the page), so a reader of the file gets the agents' positions back
// exactly as stored, to 6 significant digits.
#include <optional>
#include <string>
#include <vector>

#include "formation/api/limits.hpp"
#include "formation/core/linalg.hpp"

namespace formation::api {

namespace stream {
struct stored_run;
}

struct trajectory_plot {
  std::string title;
  std::vector<double> t;
  std::vector<core::cvector> z;  // per sample, n each
  std::vector<double> error;
  std::vector<double> min_distance;
  core::cvector desired_final;             // z_d at the last sample's time (empty: not drawn)
  std::optional<double> avoidance_radius;  // r
  std::optional<double> detection_radius;  // R
};

// Paths are drawn through at most this many samples each (the first and the
// last always among them), so a 200,000-sample run stays a small file.
inline constexpr std::size_t plot_max_points = 1500;

[[nodiscard]] std::string svg_of(const trajectory_plot& plot);

// The plot of a stored run: its trajectory, the formation in force at its
// last sample (after retargets too) and its avoidance radii.
[[nodiscard]] trajectory_plot plot_of(const stream::stored_run& run, const limits& bounds);

}  // namespace formation::api
