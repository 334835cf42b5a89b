#pragma once
// Internal: the pieces the server's SVG plots are drawn with (plot_svg.cpp,
// transient_svg.cpp): number formatting, escaping, nice ticks, framed
// panels with linear and decade axes, and polylines in page coordinates.
#include <array>
#include <cmath>
#include <cstddef>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

namespace formation::api::svg {

struct box {
  double left, top, width, height;
  [[nodiscard]] double right() const { return left + width; }
  [[nodiscard]] double bottom() const { return top + height; }
};

// Tableau's ten colours: distinct for neighbouring indices.
inline constexpr std::array<const char*, 10> palette{"#4e79a7", "#f28e2b", "#e15759", "#76b7b2",
                                                     "#59a14f", "#edc948", "#b07aa1", "#ff9da7",
                                                     "#9c755f", "#bab0ac"};

// Page coordinates: `decimals` digits after the point.
[[nodiscard]] std::string fixed(double v, int decimals = 2);
// World coordinates: 6 significant digits, enough to read values back; no "-0".
[[nodiscard]] std::string world(double v);
// Text and attribute content with <, >, & and " escaped.
[[nodiscard]] std::string escaped(const std::string& text);
// The indices drawn of `count` samples: every stride-th one so that at most
// about max_points remain, and always the last.
[[nodiscard]] std::vector<std::size_t> drawn_indices(std::size_t count, std::size_t max_points);
// Tick values at 1, 2 or 5 × 10^k covering [low, high] with about `target`
// intervals (Heckbert's nice numbers).
[[nodiscard]] std::vector<double> nice_ticks(double low, double high, int target = 5);
[[nodiscard]] std::string tick_label(double v);

// A linear map from [from_low, from_high] onto [to_low, to_high].
struct axis_map {
  double from_low, from_high, to_low, to_high;
  [[nodiscard]] double operator()(double v) const {
    const double span = from_high - from_low;
    return span == 0.0 ? (to_low + to_high) / 2
                       : to_low + (v - from_low) / span * (to_high - to_low);
  }
};

// A decade axis from the smallest positive finite value (at least
// `dynamic_range` below the largest, so a zero does not stretch it) to the
// largest, onto [b.bottom(), b.top].
struct decade_axis {
  double low_decade = 0.0, top_decade = 1.0;
  axis_map map{0.0, 1.0, 0.0, 1.0};
  [[nodiscard]] double operator()(double v) const {
    return map(std::log10(std::max(v, std::pow(10.0, low_decade))));
  }
};
[[nodiscard]] decade_axis decade_axis_of(const std::vector<double>& values, const box& b,
                                         double dynamic_range = 1e16);
// Appends the pieces in order, without the temporaries of a chain of +.
void append(std::string& out, std::initializer_list<std::string_view> pieces);

// Labels "1e-3" … at most about six of them.
void decade_ticks(std::string& out, const box& b, const decade_axis& y);

// Opens <g id=…> with the title above a framed box; the caller closes the group.
void frame(std::string& out, const box& b, const std::string& id, const std::string& title);
void x_ticks(std::string& out, const box& b, const axis_map& x, const std::string& label);
void y_tick(std::string& out, const box& b, double py, const std::string& label);
void horizontal_line(std::string& out, const box& b, double py, const std::string& id,
                     const char* colour, const char* dashes, const std::string& label);

// <?xml …><svg …> with a white background and the <title>; close with "</svg>\n".
[[nodiscard]] std::string document_open(double width, double height, const std::string& title);

// A series as one polyline in page coordinates through at most about
// max_points samples; non-finite points are left out.
template <class Y>
void series(std::string& out, const std::string& id, const std::vector<double>& t,
            const std::vector<double>& v, const axis_map& x, const Y& y, std::size_t max_points,
            const char* colour = "#1f3b73", const std::string& dashes = "") {
  out += "<polyline id=\"" + id + "\" fill=\"none\" stroke=\"" + colour +
         "\" stroke-width=\"1.5\"" +
         (dashes.empty() ? std::string() : " stroke-dasharray=\"" + dashes + "\"") + " points=\"";
  bool first = true;
  for (const std::size_t k : drawn_indices(std::min(t.size(), v.size()), max_points)) {
    if (!std::isfinite(t[k]) || !std::isfinite(v[k])) continue;
    if (!first) out += ' ';
    out += fixed(x(t[k])) + ',' + fixed(y(v[k]));
    first = false;
  }
  out += "\"/>\n";
}

}  // namespace formation::api::svg
