#include "svg_drawing.hpp"

#include <algorithm>
#include <cstdio>
#include <limits>

namespace formation::api::svg {

std::string fixed(double v, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, v);
  return buffer;
}

std::string world(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.6g", v == 0.0 ? 0.0 : v);
  return buffer;
}

std::string escaped(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::vector<std::size_t> drawn_indices(std::size_t count, std::size_t max_points) {
  std::vector<std::size_t> out;
  if (count == 0) return out;
  const std::size_t stride = (count + max_points - 1) / std::max<std::size_t>(max_points, 1);
  for (std::size_t k = 0; k < count; k += std::max<std::size_t>(stride, 1)) out.push_back(k);
  if (out.back() != count - 1) out.push_back(count - 1);
  return out;
}

std::vector<double> nice_ticks(double low, double high, int target) {
  if (!(high > low)) return {low};
  const double raw = (high - low) / target;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double fraction = raw / magnitude;
  const double step = (fraction < 1.5   ? 1
                       : fraction < 3.5 ? 2
                       : fraction < 7.5 ? 5
                                        : 10) *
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

decade_axis decade_axis_of(const std::vector<double>& values, const box& b, double dynamic_range) {
  double largest = 0.0;
  for (const double v : values) {
    if (std::isfinite(v)) largest = std::max(largest, v);
  }
  const double floor_value = largest > 0 ? largest / dynamic_range : 1.0 / dynamic_range;
  double smallest = std::numeric_limits<double>::infinity();
  for (const double v : values) {
    if (std::isfinite(v) && v > 0) smallest = std::min(smallest, std::max(v, floor_value));
  }
  if (!std::isfinite(smallest)) smallest = floor_value;
  decade_axis out;
  out.top_decade = std::ceil(std::log10(std::max(largest, smallest)) + 1e-12);
  out.low_decade = std::min(std::floor(std::log10(smallest)), out.top_decade - 1);
  out.map = {out.low_decade, out.top_decade, b.bottom(), b.top};
  return out;
}

void append(std::string& out, std::initializer_list<std::string_view> pieces) {
  for (const std::string_view p : pieces) out += p;
}

void decade_ticks(std::string& out, const box& b, const decade_axis& y) {
  const int low = static_cast<int>(y.low_decade), top = static_cast<int>(y.top_decade);
  const int every = std::max(1, (top - low + 5) / 6);
  for (int d = low; d <= top; ++d) {
    if ((d - low) % every != 0) continue;
    y_tick(out, b, y.map(d), "1e" + std::to_string(d));
  }
}

void frame(std::string& out, const box& b, const std::string& id, const std::string& title) {
  out += "<g id=\"" + id + "\">\n";
  out += "<text x=\"" + fixed(b.left) + "\" y=\"" + fixed(b.top - 10) + "\" font-weight=\"bold\">" +
         escaped(title) + "</text>\n";
  out += "<rect x=\"" + fixed(b.left) + "\" y=\"" + fixed(b.top) + "\" width=\"" + fixed(b.width) +
         "\" height=\"" + fixed(b.height) + "\" fill=\"none\" stroke=\"#444\"/>\n";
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
  out += "<line x1=\"" + fixed(b.left - 4) + "\" y1=\"" + fixed(py) + "\" x2=\"" + fixed(b.left) +
         "\" y2=\"" + fixed(py) + "\" stroke=\"#444\"/>";
  out += "<text x=\"" + fixed(b.left - 6) + "\" y=\"" + fixed(py + 4) + "\" text-anchor=\"end\">" +
         label + "</text>\n";
}

void horizontal_line(std::string& out, const box& b, double py, const std::string& id,
                     const char* colour, const char* dashes, const std::string& label) {
  out += "<line id=\"" + id + "\" x1=\"" + fixed(b.left) + "\" y1=\"" + fixed(py) + "\" x2=\"" +
         fixed(b.right()) + "\" y2=\"" + fixed(py) + "\" stroke=\"" + colour +
         "\" stroke-dasharray=\"" + dashes + "\"/>";
  out += "<text x=\"" + fixed(b.right() - 4) + "\" y=\"" + fixed(py - 4) +
         "\" text-anchor=\"end\" fill=\"" + colour + "\">" + escaped(label) + "</text>\n";
}

std::string document_open(double width, double height, const std::string& title) {
  std::string out = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  out += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + fixed(width, 0) + "\" height=\"" +
         fixed(height, 0) + "\" viewBox=\"0 0 " + fixed(width, 0) + " " + fixed(height, 0) +
         "\" font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\" font-size=\"12\">\n";
  out += "<title>" + escaped(title) + "</title>\n";
  out += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  return out;
}

}  // namespace formation::api::svg
