#include "formation/api/plot_svg.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

#include "formation/api/stream_run.hpp"
#include "formation/api/trajectory_store.hpp"
#include "svg_drawing.hpp"

namespace formation::api {
namespace {

using svg::axis_map;
using svg::box;
using svg::escaped;
using svg::fixed;
using svg::frame;
using svg::horizontal_line;
using svg::nice_ticks;
using svg::palette;
using svg::tick_label;
using svg::world;
using svg::x_ticks;
using svg::y_tick;

// The page: the paths' panel on the left, two time panels on the right.
constexpr double page_width = 1000;
constexpr double page_height = 660;
constexpr box paths_box{60, 50, 560, 560};
constexpr box error_box{700, 50, 270, 240};
constexpr box distance_box{700, 370, 270, 240};

std::vector<std::size_t> drawn_indices(std::size_t count) {
  return svg::drawn_indices(count, plot_max_points);
}

void series(std::string& out, const std::string& id, const std::vector<double>& t,
            const std::vector<double>& v, const axis_map& x, const auto& y) {
  svg::series(out, id, t, v, x, y, plot_max_points);
}

struct extent {
  double min_x = std::numeric_limits<double>::infinity(), max_x = -min_x;
  double min_y = min_x, max_y = -min_x;
  void add(std::complex<double> p) {
    if (!std::isfinite(p.real()) || !std::isfinite(p.imag())) return;
    min_x = std::min(min_x, p.real());
    max_x = std::max(max_x, p.real());
    min_y = std::min(min_y, p.imag());
    max_y = std::max(max_y, p.imag());
  }
  [[nodiscard]] bool empty() const { return !(max_x >= min_x); }
};

void paths_panel(std::string& out, const trajectory_plot& p) {
  const std::vector<std::size_t> drawn = drawn_indices(p.z.size());
  extent e;
  for (const std::size_t k : drawn) {
    for (Eigen::Index i = 0; i < p.z[k].size(); ++i) e.add(p.z[k][i]);
  }
  for (Eigen::Index i = 0; i < p.desired_final.size(); ++i) e.add(p.desired_final[i]);
  if (e.empty()) e = extent{-1, 1, -1, 1};
  // Equal scales on both axes, 6 % of room around the paths.
  const double span = std::max({e.max_x - e.min_x, e.max_y - e.min_y, 1e-9}) * 1.12;
  const double scale = std::min(paths_box.width, paths_box.height) / span;
  const double centre_x = (e.min_x + e.max_x) / 2, centre_y = (e.min_y + e.max_y) / 2;
  const double origin_x = paths_box.left + paths_box.width / 2 - scale * centre_x;
  const double origin_y = paths_box.top + paths_box.height / 2 + scale * centre_y;
  const std::string to_page = "matrix(" + world(scale) + " 0 0 " + world(-scale) + " " +
                              world(origin_x) + " " + world(origin_y) + ")";

  frame(out, paths_box, "paths-panel", "agent paths (x, y)");
  const axis_map x{centre_x - span / 2, centre_x + span / 2, paths_box.left, paths_box.right()};
  x_ticks(out, paths_box, x, "x");
  const axis_map y{centre_y - span / 2, centre_y + span / 2, paths_box.bottom(), paths_box.top};
  for (const double v : nice_ticks(y.from_low, y.from_high))
    y_tick(out, paths_box, y(v), tick_label(v));
  out += "</g>\n";

  const Eigen::Index n = p.z.empty() ? 0 : p.z.front().size();
  // Sizes in world units that come out in pixels through the transform
  // (vector-effect="non-scaling-stroke" would be simpler, but librsvg and
  // other non-browser renderers ignore it).
  const std::string marker = world(4.5 / scale);
  const std::string line = world(1.5 / scale), thin = world(1.0 / scale);
  out += "<g id=\"trajectories\" data-agents=\"" + std::to_string(n) + "\" transform=\"" + to_page +
         "\">\n";
  for (Eigen::Index i = 0; i < n; ++i) {
    const char* colour = palette[static_cast<std::size_t>(i) % palette.size()];
    out += "<polyline data-agent=\"" + std::to_string(i) + "\" fill=\"none\" stroke=\"" + colour +
           "\" stroke-width=\"" + line + "\" points=\"";
    bool first = true;
    for (const std::size_t k : drawn) {
      const std::complex<double> q = p.z[k][i];
      if (!std::isfinite(q.real()) || !std::isfinite(q.imag())) continue;
      if (!first) out += ' ';
      out += world(q.real()) + ',' + world(q.imag());
      first = false;
    }
    out += "\"/>\n";
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    const char* colour = palette[static_cast<std::size_t>(i) % palette.size()];
    const std::complex<double> start = p.z.front()[i], end = p.z.back()[i];
    const std::string agent = std::to_string(i);
    svg::append(out, {"<circle class=\"start\" data-agent=\"", agent, "\" cx=\"",
                      world(start.real()), "\" cy=\"", world(start.imag()), "\" r=\"", marker,
                      "\" fill=\"white\" stroke=\"", colour, "\" stroke-width=\"", line, "\"/>\n"});
    svg::append(out,
                {"<circle class=\"end\" data-agent=\"", agent, "\" cx=\"", world(end.real()),
                 "\" cy=\"", world(end.imag()), "\" r=\"", marker, "\" fill=\"", colour, "\"/>\n"});
  }
  out += "</g>\n";

  // The desired formation at the end: open squares, 11 px wide.
  const double half = 5.5 / scale;
  out += "<g id=\"desired\" transform=\"" + to_page + "\">\n";
  for (Eigen::Index i = 0; i < p.desired_final.size(); ++i) {
    const std::complex<double> q = p.desired_final[i];
    if (!std::isfinite(q.real()) || !std::isfinite(q.imag())) continue;
    out += "<rect data-agent=\"" + std::to_string(i) + "\" x=\"" + world(q.real() - half) +
           "\" y=\"" + world(q.imag() - half) + "\" width=\"" + world(2 * half) + "\" height=\"" +
           world(2 * half) + "\" fill=\"none\" stroke=\"#222\" stroke-width=\"" + thin + "\"/>\n";
  }
  out += "</g>\n";

  const double legend_y = paths_box.bottom() + 44;
  out += "<g id=\"legend\"><circle cx=\"" + fixed(paths_box.left + 6) + "\" cy=\"" +
         fixed(legend_y - 4) + "\" r=\"4.5\" fill=\"white\" stroke=\"#444\"/>";
  out +=
      "<text x=\"" + fixed(paths_box.left + 16) + "\" y=\"" + fixed(legend_y) + "\">start</text>";
  out += "<circle cx=\"" + fixed(paths_box.left + 76) + "\" cy=\"" + fixed(legend_y - 4) +
         "\" r=\"4.5\" fill=\"#444\"/>";
  out += "<text x=\"" + fixed(paths_box.left + 86) + "\" y=\"" + fixed(legend_y) + "\">end</text>";
  out += "<rect x=\"" + fixed(paths_box.left + 136.5) + "\" y=\"" + fixed(legend_y - 9.5) +
         "\" width=\"11\" height=\"11\" fill=\"none\" stroke=\"#222\"/>";
  out += "<text x=\"" + fixed(paths_box.left + 154) + "\" y=\"" + fixed(legend_y) +
         "\">desired formation at t = " + (p.t.empty() ? std::string("?") : world(p.t.back())) +
         "</text></g>\n";
}

axis_map time_axis(const trajectory_plot& p, const box& b) {
  const double t0 = p.t.empty() ? 0.0 : p.t.front(), t1 = p.t.empty() ? 1.0 : p.t.back();
  return {t0, t1, b.left, b.right()};
}

void error_panel(std::string& out, const trajectory_plot& p) {
  // Decades from the smallest positive error shown (at least 1e-16 of the
  // largest, so a zero does not stretch the axis) to the largest.
  const svg::decade_axis y = svg::decade_axis_of(p.error, error_box);
  frame(out, error_box, "error-panel",
        "formation error \xe2\x80\x96z \xe2\x88\x92 z_d\xe2\x80\x96 (log)");
  const axis_map x = time_axis(p, error_box);
  x_ticks(out, error_box, x, "t");
  svg::decade_ticks(out, error_box, y);
  series(out, "error", p.t, p.error, x, y);
  out += "</g>\n";
}

void distance_panel(std::string& out, const trajectory_plot& p) {
  double top = 0.0;
  for (const double d : p.min_distance) {
    if (std::isfinite(d)) top = std::max(top, d);
  }
  if (p.detection_radius) top = std::max(top, *p.detection_radius);
  if (p.avoidance_radius) top = std::max(top, *p.avoidance_radius);
  if (!(top > 0)) top = 1.0;
  top *= 1.08;
  const axis_map y{0.0, top, distance_box.bottom(), distance_box.top};

  frame(out, distance_box, "distance-panel", "minimum pair distance");
  const axis_map x = time_axis(p, distance_box);
  x_ticks(out, distance_box, x, "t");
  for (const double v : nice_ticks(0.0, top)) y_tick(out, distance_box, y(v), tick_label(v));
  if (p.detection_radius) {
    horizontal_line(out, distance_box, y(*p.detection_radius), "R-line", "#888", "2 3",
                    "R = " + world(*p.detection_radius));
  }
  if (p.avoidance_radius) {
    horizontal_line(out, distance_box, y(*p.avoidance_radius), "r-line", "#c0392b", "6 4",
                    "r = " + world(*p.avoidance_radius));
  }
  series(out, "min-distance", p.t, p.min_distance, x, y);
  out += "</g>\n";
}

}  // namespace

std::string svg_of(const trajectory_plot& p) {
  std::string out;
  const std::size_t n = p.z.empty() ? 0 : static_cast<std::size_t>(p.z.front().size());
  out.reserve(8192 + std::min(p.z.size(), plot_max_points + 1) * (n + 2) * 24);
  out += svg::document_open(page_width, page_height, p.title);
  out += "<text x=\"" + fixed(paths_box.left) + "\" y=\"22\" font-size=\"15\">" + escaped(p.title) +
         "</text>\n";
  paths_panel(out, p);
  error_panel(out, p);
  distance_panel(out, p);
  out += "</svg>\n";
  return out;
}

trajectory_plot plot_of(const stream::stored_run& run, const limits& bounds) {
  trajectory_plot p;
  for_each_chunk(*run.db, run.id, [&p](const std::vector<core::simulation_sample>& samples) {
    for (const core::simulation_sample& s : samples) {
      p.t.push_back(s.t);
      p.error.push_back(s.error);
      p.min_distance.push_back(std::isfinite(s.min_distance)
                                   ? s.min_distance
                                   : std::numeric_limits<double>::quiet_NaN());
      p.z.push_back(s.z);
    }
    return true;
  });
  if (!p.t.empty()) {
    const stream::formation_schedule schedule(run.document, bounds);
    p.desired_final = schedule.at(p.t.back()).desired(p.t.back()).position;
  }
  const json& request = run.document.at("request");
  if (request.contains("avoidance") && request["avoidance"].is_object()) {
    p.detection_radius = request["avoidance"].at("detection_radius").get<double>();
    p.avoidance_radius = request["avoidance"].at("avoidance_radius").get<double>();
  }
  const std::size_t n = p.z.empty() ? 0 : static_cast<std::size_t>(p.z.front().size());
  p.title = "simulation " + run.id + ": " + std::to_string(n) + " agents, t from " +
            (p.t.empty() ? std::string("?") : world(p.t.front())) + " to " +
            (p.t.empty() ? std::string("?") : world(p.t.back()));
  return p;
}

}  // namespace formation::api
