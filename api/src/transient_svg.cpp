// GET /api/v1/stabilizers/{id}/transient.svg: ‖e^{Ft}‖₂ of one or several
// stored stabilizers on a decade axis, each curve labelled with its id,
// objective, pairing and grid peak.
#include <algorithm>
#include <array>
#include <string>
#include <vector>

#include "formation/core/pairing.hpp"
#include "responses.hpp"
#include "stabilizer_views.hpp"
#include "svg_drawing.hpp"

namespace formation::api::detail {
namespace {

constexpr double page_width = 760;
constexpr svg::box panel{70, 60, 660, 320};
constexpr double legend_line = 20;
// Curves that coincide stay visible: each one has its own dash pattern.
constexpr std::array<const char*, 4> dash_patterns{"", "9 4", "3 3", "12 3 3 3"};
constexpr std::size_t max_compared = 7;
constexpr std::size_t max_drawn_points = 2000;

struct labelled_curve {
  std::string label;
  core::transient_curve curve;
};

std::vector<std::string> compared_ids(const std::string& query) {
  std::vector<std::string> ids;
  const auto list = query_parameter(query, "compare");
  if (!list) return ids;
  std::size_t from = 0;
  while (from <= list->size()) {
    const std::size_t comma = std::min(list->find(',', from), list->size());
    const std::string id = list->substr(from, comma - from);
    if (id.empty()) throw bad_request("compare is a comma-separated list of stabilizer ids");
    ids.push_back(id);
    if (ids.size() > max_compared) {
      throw bad_request("compare names at most " + std::to_string(max_compared) + " stabilizers");
    }
    from = comma + 1;
  }
  return ids;
}

std::string label_of(const json& doc, const std::string& id, const core::transient_curve& c) {
  const auto pairing = doc.value("pairing", std::vector<int>{});
  const bool given =
      pairing.empty() || pairing == core::identity_pairing(static_cast<int>(pairing.size()));
  const double peak = *std::max_element(c.norms.begin(), c.norms.end());
  return id + ": " + doc.value("objective", std::string("margin")) + ", " +
         (given ? "given" : "permuted") + " pairing, peak " + svg::world(peak);
}

void draw(std::string& out, const std::vector<labelled_curve>& curves, bool second_order) {
  std::vector<double> all{1.0};
  for (const auto& c : curves) all.insert(all.end(), c.curve.norms.begin(), c.curve.norms.end());
  const svg::decade_axis y = svg::decade_axis_of(all, panel, 1e12);
  const auto& times = curves.front().curve.times;
  const svg::axis_map x{times.front(), times.back(), panel.left, panel.right()};
  svg::frame(out, panel, "transient-panel",
             second_order ? "\xe2\x80\x96"
                            "e^{Mt}\xe2\x80\x96\xe2\x82\x82 (log)"
                          : "\xe2\x80\x96"
                            "e^{\xe2\x88\x92Kt}\xe2\x80\x96\xe2\x82\x82 (log)");
  svg::x_ticks(out, panel, x, "t");
  svg::decade_ticks(out, panel, y);
  svg::horizontal_line(out, panel, y(1.0), "unit-line", "#888", "2 3", "1");
  for (std::size_t i = 0; i < curves.size(); ++i) {
    const char* colour = svg::palette[i % svg::palette.size()];
    svg::series(out, "curve-" + std::to_string(i), curves[i].curve.times, curves[i].curve.norms, x,
                y, max_drawn_points, colour, dash_patterns[i % dash_patterns.size()]);
  }
  out += "</g>\n<g id=\"legend\">\n";
  for (std::size_t i = 0; i < curves.size(); ++i) {
    const double line_y = panel.bottom() + 52 + legend_line * static_cast<double>(i);
    const double left = panel.left;
    out += "<line x1=\"" + svg::fixed(left) + "\" y1=\"" + svg::fixed(line_y) + "\" x2=\"" +
           svg::fixed(left + 28) + "\" y2=\"" + svg::fixed(line_y) + "\" stroke=\"" +
           svg::palette[i % svg::palette.size()] + "\" stroke-width=\"2\"" +
           (i % dash_patterns.size() == 0 ? std::string()
                                          : std::string(" stroke-dasharray=\"") +
                                                dash_patterns[i % dash_patterns.size()] + "\"") +
           "/>";
    out += "<text x=\"" + svg::fixed(left + 36) + "\" y=\"" + svg::fixed(line_y + 4) +
           "\" font-size=\"11\">" + svg::escaped(curves[i].label) + "</text>\n";
  }
  out += "</g>\n";
}

api_error other_dynamics(const std::string& other, const std::string& id) {
  return bad_request("stabilizer " + other + " is for the other dynamics than " + id);
}

}  // namespace

response transient_svg_response(store& db, const limits& bounds, const request& req,
                                const std::string& id) {
  const compute_budget budget(bounds, req.abandoned);
  const std::string query = split(req.target).query;
  const json first = load(db, "stabilizers", id);
  const transient_request grid = transient_request_of(first, query, bounds);
  const bool second_order = first.value("dynamics", std::string("single")) == "double";
  std::vector<std::pair<std::string, json>> docs{{id, first}};
  for (const std::string& other : compared_ids(query)) {
    json doc = load(db, "stabilizers", other);
    if ((doc.value("dynamics", std::string("single")) == "double") != second_order) {
      throw other_dynamics(other, id);
    }
    docs.emplace_back(other, std::move(doc));
  }
  std::vector<labelled_curve> curves;
  for (const auto& [name, doc] : docs) {
    core::transient_curve c = curve_of(stored_gain_of(doc, bounds), grid, budget);
    curves.push_back({label_of(doc, name, c), std::move(c)});
  }
  const double page_height = panel.bottom() + 60 + legend_line * static_cast<double>(curves.size());
  std::string out = svg::document_open(page_width, page_height, "transient of " + id);
  out += "<text x=\"" + svg::fixed(panel.left) + "\" y=\"24\" font-size=\"15\">" +
         svg::escaped("How far an initial error grows before it decays") + "</text>\n";
  draw(out, curves, second_order);
  out += "</svg>\n";
  response r;
  r.content_type = "image/svg+xml";
  r.body = std::move(out);
  return r;
}

}  // namespace formation::api::detail
