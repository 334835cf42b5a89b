// Views of a stored stabilizer, computed from its document:
//   GET /api/v1/stabilizers/{id}/gain            K_z = Φ⁻¹DP and K_ξ = DPΦ⁻¹
//   GET /api/v1/stabilizers/{id}/transient       ‖e^{Ft}‖₂ over a time grid
//   GET /api/v1/stabilizers/{id}/transient.svg   the same, drawn (with ?compare=)
#include "stabilizer_views.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "formation/api/compute_budget.hpp"
#include "formation/api/json_text.hpp"
#include "formation/api/transform_json.hpp"
#include "formation/core/pairing.hpp"
#include "formation/core/quality.hpp"
#include "responses.hpp"
#include "routes.hpp"

namespace formation::api::detail {
namespace {

constexpr int default_points = 201;
constexpr double max_horizon = 1e6;

// The z- and ξ-domain gains of one diagonal (D, or D₁ or D₂ of a double integrator).
struct domain_gains {
  core::cmatrix z;   // Φ⁻¹DP
  core::cmatrix xi;  // DPΦ⁻¹
};

domain_gains gains_of(const core::cmatrix& inverse, const core::cvector& d,
                      const std::vector<int>& pairing) {
  return {core::paired_gain(inverse, d, pairing),
          d.asDiagonal() * core::permuted_rows(inverse, pairing)};
}

void append_matrix(std::string& out, const core::cmatrix& m) {
  out += '[';
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    if (i > 0) out += ',';
    text::append_complex_vector(out, core::cvector(m.row(i).transpose()));
  }
  out += ']';
}

double query_number(const std::string& query, const char* key, double fallback) {
  const auto text = query_parameter(query, key);
  if (!text) return fallback;
  double value = 0.0;
  const char* end = text->data() + text->size();
  const auto [stop, error] = std::from_chars(text->data(), end, value);
  if (error != std::errc() || stop != end || text->empty()) {
    throw bad_request(std::string(key) + " must be a number, not \"" + *text + "\"");
  }
  return value;
}

// Where the quality report's a-priori bound β·e^{−αt} has fallen to 1 %
// (quality.hpp): past it the curve is below 0.01. Ten time constants when
// the document has no report.
double default_horizon(const json& doc) {
  const json& quality = doc.value("quality", json::object());
  const json peak = quality.is_object() ? quality.value("transient_peak", json()) : json();
  if (peak.is_object() && peak.value("bound", json()).is_number() &&
      peak.value("bound_rate", json()).is_number()) {
    const double bound = peak["bound"].get<double>(), rate = peak["bound_rate"].get<double>();
    const double time = peak.value("time", 0.0);
    if (std::isfinite(bound) && bound >= 1.0 && rate > 0.0) {
      return std::max(std::log(100.0 * bound) / rate, 3.0 * time);
    }
  }
  return 10.0 / doc.at("decay_rate").get<double>();
}

}  // namespace

stored_gain stored_gain_of(const json& doc, const limits& bounds) {
  stored_gain out;
  const core::transform t = transform_from_spec(doc.at("transform"), bounds, "/transform");
  out.n = t.size();
  out.second_order = doc.value("dynamics", std::string("single")) == "double";
  out.pairing = doc.value("pairing", core::identity_pairing(out.n));
  out.inverse = t.inverse();
  out.d = doc.at("d").get<core::cvector>();
  if (out.second_order) out.d2 = doc.at("d2").get<core::cvector>();
  return out;
}

transient_request transient_request_of(const json& doc, const std::string& query,
                                       const limits& bounds) {
  transient_request out;
  out.horizon = query_number(query, "horizon", default_horizon(doc));
  if (!std::isfinite(out.horizon) || !(out.horizon > 0.0) || out.horizon > max_horizon) {
    throw bad_request("horizon must be > 0 and at most 1e6");
  }
  const double points = query_number(query, "points", default_points);
  const double most =
      static_cast<double>(std::min<long>(bounds.max_samples, core::max_transient_points));
  if (!(points >= 2.0 && points <= most) || points != std::floor(points)) {
    throw bad_request("points must be a whole number from 2 to " +
                      std::to_string(static_cast<long>(most)) + " (--max-samples)");
  }
  out.points = static_cast<int>(points);
  return out;
}

core::transient_curve curve_of(const stored_gain& g, const transient_request& r,
                               const compute_budget& budget) {
  const bool real =
      g.inverse.imag().cwiseAbs().maxCoeff() == 0.0 && g.d.imag().cwiseAbs().maxCoeff() == 0.0;
  budget.admit(cost::transient_curve(g.n, g.second_order, real, r.points),
               "the transient curve of " + std::to_string(r.points) +
                   " points at n = " + std::to_string(g.n));
  return budget.run([&] {
    const core::cmatrix k = core::paired_gain(g.inverse, g.d, g.pairing);
    if (!g.second_order) {
      return core::single_transient_curve(k, r.horizon, r.points, budget.interrupt());
    }
    return core::double_transient_curve(k, core::paired_gain(g.inverse, *g.d2, g.pairing),
                                        r.horizon, r.points, budget.interrupt());
  });
}

// O(n²) beyond reading the transform, written as text: no DOM of 2–4 n×n
// complex matrices.
response gain_response(const stored_gain& g) {
  std::string body = "{\"dynamics\":";
  body += g.second_order ? "\"double\"" : "\"single\"";
  body += ",\"pairing\":" + json(g.pairing).dump();
  const domain_gains first = gains_of(g.inverse, g.d, g.pairing);
  body += g.second_order ? ",\"position_gain_z\":" : ",\"gain_z\":";
  append_matrix(body, first.z);
  body += g.second_order ? ",\"position_gain_xi\":" : ",\"gain_xi\":";
  append_matrix(body, first.xi);
  if (g.second_order) {
    const domain_gains second = gains_of(g.inverse, *g.d2, g.pairing);
    body += ",\"velocity_gain_z\":";
    append_matrix(body, second.z);
    body += ",\"velocity_gain_xi\":";
    append_matrix(body, second.xi);
  }
  body += '}';
  response out;
  out.body = std::move(body);
  return out;
}

json curve_json(const core::transient_curve& c, const transient_request& r) {
  const auto peak = std::max_element(c.norms.begin(), c.norms.end());
  const auto at = static_cast<std::size_t>(peak - c.norms.begin());
  return {{"horizon", r.horizon},
          {"points", r.points},
          {"times", c.times},
          {"norms", c.norms},
          {"grid_peak", {{"value", *peak}, {"time", c.times[at]}}}};
}

void add_stabilizer_view_routes(router& r, store& db, const limits& bounds) {
  r.add(
      "GET", "/api/v1/stabilizers/{id}/gain",
      [&db, &bounds](const request&, const path_params& p) {
        return gain_response(stored_gain_of(load(db, "stabilizers", p.at("id")), bounds));
      },
      route_cost::compute);
  r.add(
      "GET", "/api/v1/stabilizers/{id}/transient",
      [&db, &bounds](const request& req, const path_params& p) {
        const compute_budget budget(bounds, req.abandoned);
        const json doc = load(db, "stabilizers", p.at("id"));
        const transient_request t = transient_request_of(doc, split(req.target).query, bounds);
        json out = curve_json(curve_of(stored_gain_of(doc, bounds), t, budget), t);
        out["dynamics"] = doc.value("dynamics", std::string("single"));
        return json_response(200, out);
      },
      route_cost::compute);
  r.add(
      "GET", "/api/v1/stabilizers/{id}/transient.svg",
      [&db, &bounds](const request& req, const path_params& p) {
        return transient_svg_response(db, bounds, req, p.at("id"));
      },
      route_cost::compute);
}

}  // namespace formation::api::detail
