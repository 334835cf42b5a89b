// POST /api/v1/stabilizers, GET /api/v1/stabilizers/{id} and
// POST /api/v1/stabilizers/verify.
#include "formation/api/compute_budget.hpp"
#include "formation/core/double_integrator.hpp"
#include "formation/core/spectrum.hpp"
#include "formation/core/stabilizer.hpp"
#include "formation/core/verification.hpp"
#include "responses.hpp"
#include "routes.hpp"

namespace formation::api::detail {
namespace {

json certificate_json(const core::lyapunov_certificate& c) {
  return {{"certified", c.certified},
          {"residual", c.residual},
          {"rounding", c.rounding},
          {"p_norm", c.p_norm},
          {"definiteness_shift", c.definiteness_shift}};
}

// Single integrator: the loop's eigenvalues are those of DΦ⁻¹, so its decay
// rate is their min Re λ.
json single_json(const core::single_verification& v) {
  return {{"stable", v.stable},
          {"eigenvalues", v.eigenvalues},
          {"min_real_part", v.min_real_part},
          {"decay_rate", v.min_real_part},
          {"eigenvalue_ratio", v.margin},
          {"closed_loop_eigenvalues", v.closed_loop_eigenvalues},
          {"certificate", certificate_json(v.certificate)}};
}

// Double integrator: `eigenvalues` are σ = eig(D₁Φ⁻¹), which shape the loop
// but are not its eigenvalues; the loop's are closed_loop_eigenvalues.
json double_json(const core::double_verification& v) {
  json out = {{"stable", v.stable},
              {"eigenvalues", v.eigenvalues},
              {"sigma_min_real_part", v.min_real_part},
              {"sigma_eigenvalue_ratio", core::margin(v.eigenvalues)},
              {"closed_loop_eigenvalues", v.closed_loop_eigenvalues},
              {"decay_rate", v.decay_rate},
              {"certificate", certificate_json(v.certificate)}};
  if (v.gamma) out["gamma"] = *v.gamma;
  if (v.gamma_min) out["gamma_min"] = *v.gamma_min;
  return out;
}

bool wants_double(const json& body) {
  const auto dynamics = field<std::optional<std::string>>(body, "dynamics").value_or("single");
  if (dynamics != "single" && dynamics != "double") {
    throw invalid_field("/dynamics", "dynamics must be \"single\" or \"double\"");
  }
  return dynamics == "double";
}

core::stabilizer_options stabilizer_options_of(const json& body) {
  core::stabilizer_options options;
  if (const auto f = field<std::optional<std::string>>(body, "field")) {
    if (*f == "real") {
      options.requested_field = core::field::real_numbers;
    } else if (*f == "complex") {
      options.requested_field = core::field::complex_numbers;
    } else {
      throw invalid_field("/field", "field must be \"real\" or \"complex\"");
    }
  }
  options.rate = field<std::optional<double>>(body, "rate");
  options.polish = field<std::optional<bool>>(body, "polish").value_or(true);
  return options;
}

// The stabilizer's fields of the stored document (single or double integrator).
void describe_stabilizer(const json& body, const core::transform& t,
                         const core::stabilizer_options& options, bool second_order, json& doc) {
  if (!second_order) {
    const auto result = core::stabilize_single(t, options);
    if (const auto* failure = std::get_if<core::no_stabilizer>(&result))
      throw no_stabilizer_error(*failure);
    const auto& s = std::get<core::single_stabilizer>(result);
    doc.update(single_json(s.verified));
    doc["dynamics"] = "single";
    doc["d"] = s.d;
    doc["ordering"] = s.ordering;
    doc["real"] = s.real;
  } else {
    core::double_options options2;
    options2.single = options;
    options2.gamma = field<std::optional<double>>(body, "gamma");
    const auto result = core::stabilize_double(t, options2);
    if (const auto* failure = std::get_if<core::no_stabilizer>(&result))
      throw no_stabilizer_error(*failure);
    const auto& s = std::get<core::double_stabilizer>(result);
    doc.update(double_json(s.verified));
    doc["dynamics"] = "double";
    doc["d"] = s.d1.d;
    doc["d2"] = s.d2;
    doc["gamma"] = s.gamma;
    doc["gamma_min"] = s.gamma_min;
    doc["ordering"] = s.d1.ordering;
    doc["real"] = s.d1.real;
  }
}

// Admits the stabilizer's first attempt and its check from the cost model,
// and arms its search with the budget: the greedy search is admitted (or
// refused) when the search comes to it.
core::stabilizer_options budgeted(core::stabilizer_options options, const compute_budget& budget,
                                  const core::transform& t, bool second_order) {
  const int n = t.size();
  const bool real = t.is_real() && options.requested_field != core::field::complex_numbers;
  // The first try's figure includes its verification; a double integrator's
  // 2n×2n one comes on top.
  budget.admit(
      cost::stabilizer_first_try(n, real) + (second_order ? cost::verification(n, true) : 0.0),
      "a stabilizer at n = " + std::to_string(n));
  options.stop = budget.interrupt();
  options.before_search = [&budget](int agents, bool real_search) {
    budget.admit(cost::greedy_search(agents, real_search),
                 "the greedy stabilizer search at n = " + std::to_string(agents) +
                     " (the unit-step D did not stabilize)");
  };
  return options;
}

response create_stabilizer(store& db, const limits& bounds, const request& req) {
  const compute_budget budget(bounds, req.abandoned);  // reading the request counts too
  const json body = parse_object(req.body, bounds.max_json_depth);
  allow_only(body, {"transform", "transform_id", "dynamics", "field", "rate", "polish", "gamma"});
  const resolved_transform t = resolve_transform(body, db, bounds);
  const bool second_order = wants_double(body);
  if (!second_order && body.contains("gamma")) {
    throw invalid_field("/gamma", "gamma needs \"dynamics\": \"double\"");
  }
  const core::stabilizer_options options =
      budgeted(stabilizer_options_of(body), budget, t.transform, second_order);
  json doc = {{"transform", t.spec}};
  if (!t.id.empty()) doc["transform_id"] = t.id;
  budget.run([&] { describe_stabilizer(body, t.transform, options, second_order, doc); });
  return created("/api/v1/stabilizers", db.create("stabilizers", doc), doc);
}

response verify(store& db, const limits& bounds, const request& req) {
  const compute_budget budget(bounds, req.abandoned);  // reading the request counts too
  const json body = parse_object(req.body, bounds.max_json_depth);
  allow_only(body, {"transform", "transform_id", "d", "dynamics", "gamma", "d2"});
  const resolved_transform t = resolve_transform(body, db, bounds);
  const auto d = field<core::cvector>(body, "d");
  if (d.size() != t.transform.size()) {
    throw invalid_field("/d", "d has " + std::to_string(d.size()) + " entries, the transform n = " +
                                  std::to_string(t.transform.size()));
  }
  const core::cmatrix& inverse = t.transform.inverse();
  const bool second_order = wants_double(body);
  if (!second_order && (body.contains("gamma") || body.contains("d2"))) {
    throw invalid_field(body.contains("gamma") ? "/gamma" : "/d2",
                        "gamma and d2 need \"dynamics\": \"double\"");
  }
  budget.admit(cost::verification(t.transform.size(), second_order),
               "the verification at n = " + std::to_string(t.transform.size()));
  if (!second_order) {
    return json_response(200, single_json(budget.run([&] {
                           return core::verify_single(inverse, d, budget.interrupt());
                         })));
  }
  const auto gamma = field<std::optional<double>>(body, "gamma");
  auto d2 = field<std::optional<core::cvector>>(body, "d2");
  if (gamma && d2) throw invalid_field("/d2", "give either gamma or d2, not both");
  if (d2 && d2->size() != d.size()) {
    throw invalid_field("/d2", "d2 must have as many entries as d");
  }
  if (!d2) {
    double g = 0.0;
    if (gamma) {
      if (!(std::isfinite(*gamma) && *gamma > 0.0)) {
        throw invalid_field("/gamma", "gamma must be a finite positive number");
      }
      g = *gamma;
    } else {
      const core::cvector sigma = core::eigenvalues(core::cmatrix(d.asDiagonal() * inverse));
      if (!std::isfinite(core::gamma_min(sigma))) {
        throw invalid_field("/d",
                            "some eigenvalue of D1·inverse(Phi) has Re <= 0: no gamma "
                            "stabilizes this D1; give gamma or d2 to check one anyway");
      }
      g = core::default_gamma(sigma);
    }
    d2 = core::cvector(g * d);
  }
  json out = double_json(
      budget.run([&] { return core::verify_double(inverse, d, *d2, budget.interrupt()); }));
  out["d2"] = *d2;
  return json_response(200, out);
}

}  // namespace

void add_stabilizer_routes(router& r, store& db, const limits& bounds) {
  r.add("POST", "/api/v1/stabilizers", [&db, &bounds](const request& req, const path_params&) {
    return create_stabilizer(db, bounds, req);
  });
  r.add("POST", "/api/v1/stabilizers/verify",
        [&db, &bounds](const request& req, const path_params&) { return verify(db, bounds, req); });
  r.add("GET", "/api/v1/stabilizers/{id}", [&db](const request&, const path_params& p) {
    return stored_document(db, "stabilizers", p.at("id"));
  });
}

}  // namespace formation::api::detail
