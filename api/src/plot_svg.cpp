#include "formation/api/plot_svg.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

#include "formation/api/stream_run.hpp"
#include "formation/api/trajectory_store.hpp"

namespace formation::api {
namespace {

// The page: the paths' panel on the left, two time panels on the right.
constexpr double page_width = 1000;
constexpr double page_height = 660;
struct box {
  double left, top, width, height;
  [[nodiscard]] double right() const { return left + width; }
  [[nodiscard]] double bottom() const { return top + height; }
};
constexpr box paths_box{60, 50, 560, 560};
constexpr box error_box{700, 50, 270, 240};
constexpr box distance_box{700, 370, 270, 240};

// Tableau's ten colours: distinct for neighbouring agent numbers.
constexpr std::array<const char*, 10> palette{"#4e79a7", "#f28e2b", "#e15759", "#76b7b2",
                                              "#59a14f", "#edc948", "#b07aa1", "#ff9da7",
                                              "#9c755f", "#bab0ac"};

std::string fixed(double v, int decimals = 2) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, v);
  return buffer;
}

// World coordinates: 6 significant digits, enough to read positions back.
std::string world(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.6g", v == 0.0 ? 0.0 : v);  // no "-0"
  return buffer;
}

std::string escaped(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// The samples drawn: every stride-th one and always the last.
std::vector<std::size_t> drawn_indices(std::size_t count) {
  std::vector<std::size_t> out;
  if (count == 0) return out;
  const std::size_t stride = (count + plot_max_points - 1) / plot_max_points;
  for (std::size_t k = 0; k < count; k += stride) out.push_back(k);
  if (out.back() != count - 1) out.push_back(count - 1);
  return out;
}

// Tick values at 1, 2 or 5 × 10^k covering [low, high] with about `target`
// intervals (Heckbert's nice numbers).
std::vector<double> nice_ticks(double low, double high, int target = 5) {
  if (!(high > low)) return {low};
  const double raw = (high - low) / target;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double fraction = raw / magnitude;
  const double step = (fraction < 1.5 ? 1 : fraction < 3.5 ? 2 : fraction < 7.5 ? 5 : 10) *
                      magnitude;
  std::vector<double> out;
  for (double v = std::ceil(low / step) * step; v <= high + step * 1e-9; v += step) {
    out.push_back(std::abs(v) < step * 1e-9 ? 0.0 : v);
  }
  return out;
}

std::string tick_label(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", v);
  return buffer;
}

// A linear map from [from_low, from_high] onto [to_low, to_high].
struct axis_map {
  double from_low, from_high, to_low, to_high;
  [[nodiscard]] double operator()(double v) const {
    const double span = from_high - from_low;
    return span == 0.0 ? (to_low + to_high) / 2
                       : to_low + (v - from_low) / span * (to_high - to_low);
  }
};

void frame(std::string& out, const box& b, const std::string& id, const std::string& title) {
  out += "<g id=\"" + id + "\">\n";
  out += "<text x=\"" + fixed(b.left) + "\" y=\"" + fixed(b.top - 10) +
         "\" font-weight=\"bold\">" + escaped(title) + "</text>\n";
  out += "<rect x=\"" + fixed(b.left) + "\" y=\"" + fixed(b.top) + "\" width=\"" +
         fixed(b.width) + "\" height=\"" + fixed(b.height) +
         "\" fill=\"none\" stroke=\"#444\"/>\n";
}

void x_ticks(std::string& out, const box& b, const axis_map& x, const std::string& label) {
  for (const double v : nice_ticks(x.from_low, x.from_high)) {
    const double px = x(v);
    out += "<line x1=\"" + fixed(px) + "\" y1=\"" + fixed(b.bottom()) + "\" x2=\"" + fixed(px) +
           "\" y2=\"" + fixed(b.bottom() + 4) + "\" stroke=\"#444\"/>";
    out += "<text x=\"" + fixed(px) + "\" y=\"" + fixed(b.bottom() + 16) +
           "\" text-anchor=\"middle\">" + tick_label(v) + "</text>\n";
  }
  out += "<text x=\"" + fixed(b.left + b.width / 2) + "\" y=\"" + fixed(b.bottom() + 32) +
         "\" text-anchor=\"middle\">" + escaped(label) + "</text>\n";
}

void y_tick(std::string& out, const box& b, double py, const std::string& label) {
  out += "<line x1=\"" + fixed(b.left - 4) + "\" y1=\"" + fixed(py) + "\" x2=\"" +
         fixed(b.left) + "\" y2=\"" + fixed(py) + "\" stroke=\"#444\"/>";
  out += "<text x=\"" + fixed(b.left - 6) + "\" y=\"" + fixed(py + 4) +
         "\" text-anchor=\"end\">" + label + "</text>\n";
}

void horizontal_line(std::string& out, const box& b, double py, const std::string& id,
                     const char* colour, const char* dashes, const std::string& label) {
  out += "<line id=\"" + id + "\" x1=\"" + fixed(b.left) + "\" y1=\"" + fixed(py) + "\" x2=\"" +
         fixed(b.right()) + "\" y2=\"" + fixed(py) + "\" stroke=\"" + colour +
         "\" stroke-dasharray=\"" + dashes + "\"/>";
  out += "<text x=\"" + fixed(b.right() - 4) + "\" y=\"" + fixed(py - 4) +
         "\" text-anchor=\"end\" fill=\"" + colour + "\">" + escaped(label) + "</text>\n";
}

// A series as one polyline in page coordinates; non-finite points are left out.
void series(std::string& out, const std::string& id, const std::vector<double>& t,
            const std::vector<double>& v, const axis_map& x, const auto& y) {
  out += "<polyline id=\"" + id + "\" fill=\"none\" stroke=\"#1f3b73\" stroke-width=\"1.5\" points=\"";
  bool first = true;
  for (const std::size_t k : drawn_indices(std::min(t.size(), v.size()))) {
    if (!std::isfinite(t[k]) || !std::isfinite(v[k])) continue;
    if (!first) out += ' ';
    out += fixed(x(t[k])) + ',' + fixed(y(v[k]));
    first = false;
  }
  out += "\"/>\n";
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
  for (const double v : nice_ticks(y.from_low, y.from_high)) y_tick(out, paths_box, y(v), tick_label(v));
  out += "</g>\n";

  const Eigen::Index n = p.z.empty() ? 0 : p.z.front().size();
  // Sizes in world units that come out in pixels through the transform
  // (vector-effect="non-scaling-stroke" would be simpler, but librsvg and
  // other non-browser renderers ignore it).
  const std::string marker = world(4.5 / scale);
  const std::string line = world(1.5 / scale), thin = world(1.0 / scale);
  out += "<g id=\"trajectories\" data-agents=\"" + std::to_string(n) + "\" transform=\"" +
         to_page + "\">\n";
  for (Eigen::Index i = 0; i < n; ++i) {
    const char* colour = palette[static_cast<std::size_t>(i) % palette.size()];
    out += "<polyline data-agent=\"" + std::to_string(i) + "\" fill=\"none\" stroke=\"" +
           colour + "\" stroke-width=\"" + line + "\" points=\"";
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
    out += "<circle class=\"start\" data-agent=\"" + std::to_string(i) + "\" cx=\"" +
           world(start.real()) + "\" cy=\"" + world(start.imag()) + "\" r=\"" + marker +
           "\" fill=\"white\" stroke=\"" + colour + "\" stroke-width=\"" + line + "\"/>\n";
    out += "<circle class=\"end\" data-agent=\"" + std::to_string(i) + "\" cx=\"" +
           world(end.real()) + "\" cy=\"" + world(end.imag()) + "\" r=\"" + marker +
           "\" fill=\"" + colour + "\"/>\n";
  }
  out += "</g>\n";

  // The desired formation at the end: open squares, 11 px wide.
  const double half = 5.5 / scale;
  out += "<g id=\"desired\" transform=\"" + to_page + "\">\n";
  for (Eigen::Index i = 0; i < p.desired_final.size(); ++i) {
    const std::complex<double> q = p.desired_final[i];
    if (!std::isfinite(q.real()) || !std::isfinite(q.imag())) continue;
    out += "<rect data-agent=\"" + std::to_string(i) + "\" x=\"" + world(q.real() - half) +
           "\" y=\"" + world(q.imag() - half) + "\" width=\"" + world(2 * half) +
           "\" height=\"" + world(2 * half) +
           "\" fill=\"none\" stroke=\"#222\" stroke-width=\"" + thin + "\"/>\n";
  }
  out += "</g>\n";

  const double legend_y = paths_box.bottom() + 44;
  out += "<g id=\"legend\"><circle cx=\"" + fixed(paths_box.left + 6) + "\" cy=\"" +
         fixed(legend_y - 4) + "\" r=\"4.5\" fill=\"white\" stroke=\"#444\"/>";
  out += "<text x=\"" + fixed(paths_box.left + 16) + "\" y=\"" + fixed(legend_y) + "\">start</text>";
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
  double largest = 0.0;
  for (const double e : p.error) {
    if (std::isfinite(e)) largest = std::max(largest, e);
  }
  const double floor_value = largest > 0 ? largest * 1e-16 : 1e-16;
  double smallest = std::numeric_limits<double>::infinity();
  for (const double e : p.error) {
    if (std::isfinite(e) && e > 0) smallest = std::min(smallest, std::max(e, floor_value));
  }
  if (!std::isfinite(smallest)) smallest = floor_value;
  const double top_decade = std::ceil(std::log10(std::max(largest, smallest)) + 1e-12);
  const double low_decade = std::min(std::floor(std::log10(smallest)), top_decade - 1);
  const axis_map log_y{low_decade, top_decade, error_box.bottom(), error_box.top};
  const auto y = [&](double e) { return log_y(std::log10(std::max(e, std::pow(10.0, low_decade)))); };

  frame(out, error_box, "error-panel", "formation error \xe2\x80\x96z \xe2\x88\x92 z_d\xe2\x80\x96 (log)");
  const axis_map x = time_axis(p, error_box);
  x_ticks(out, error_box, x, "t");
  const int decades = static_cast<int>(top_decade - low_decade);
  const int every = std::max(1, (decades + 5) / 6);
  for (int d = static_cast<int>(low_decade); d <= static_cast<int>(top_decade); ++d) {
    if ((d - static_cast<int>(low_decade)) % every != 0) continue;
    y_tick(out, error_box, log_y(d), "1e" + std::to_string(d));
  }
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
  out += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  out += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + fixed(page_width, 0) +
         "\" height=\"" + fixed(page_height, 0) + "\" viewBox=\"0 0 " + fixed(page_width, 0) +
         " " + fixed(page_height, 0) +
         "\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\" font-size=\"12\">\n";
  out += "<title>" + escaped(p.title) + "</title>\n";
  out += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  out += "<text x=\"" + fixed(paths_box.left) + "\" y=\"22\" font-size=\"15\">" +
         escaped(p.title) + "</text>\n";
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
