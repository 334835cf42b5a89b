// POST /api/v1/stabilizers, GET /api/v1/stabilizers/{id} and
// POST /api/v1/stabilizers/verify.
#include "formation/api/compute_budget.hpp"
#include "formation/api/transform_json.hpp"
#include "formation/core/double_integrator.hpp"
#include "formation/core/linalg.hpp"
#include "formation/core/pairing.hpp"
#include "formation/core/quality.hpp"
#include "formation/core/spectrum.hpp"
#include "formation/core/stabilizer.hpp"
#include "formation/core/stabilizer_design.hpp"
#include "formation/core/verification.hpp"
#include "responses.hpp"
#include "routes.hpp"
#include "stabilizer_json.hpp"
#include "stabilizer_views.hpp"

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
          {"eigenvalue_ratio", v.eigenvalue_ratio},
          {"closed_loop_eigenvalues", v.closed_loop_eigenvalues},
          {"certificate", certificate_json(v.certificate)}};
}

// Double integrator: `eigenvalues` are σ = eig(D₁Φ⁻¹), which shape the loop
// but are not its eigenvalues; the loop's are closed_loop_eigenvalues.
json double_json(const core::double_verification& v) {
  json out = {{"stable", v.stable},
              {"eigenvalues", v.eigenvalues},
              {"sigma_min_real_part", v.min_real_part},
              {"sigma_eigenvalue_ratio", core::eigenvalue_ratio(v.eigenvalues)},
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
  // Unpolished by default, as a simulation's own (docs/stabilizers.md §5).
  options.polish = field<std::optional<bool>>(body, "polish").value_or(false);
  return options;
}

// The design's fields of a stored stabilizer beside its verification: the
// pairing σ, the objective and how it went, and the quality report.
void describe_design(const core::single_stabilizer& s, const core::design_options& options,
                     json& doc) {
  doc["d"] = s.d;
  doc["ordering"] = s.ordering;
  doc["real"] = s.real;
  doc["pairing"] =
      s.pairing.empty() ? core::identity_pairing(static_cast<int>(s.d.size())) : s.pairing;
  doc["objective"] = std::string(core::to_string(options.objective));
}

// lq's second descent (core::minimise_lq), null when there was none.
json chain_start_json(const std::optional<core::chain_descent>& chain) {
  if (!chain) return nullptr;
  return {{"best_scaled_start", chain->objective_scaled},
          {"value", chain->objective},
          {"iterations", chain->iterations},
          {"stopped_because", chain->stopped_because},
          {"chosen", chain->chosen}};
}

// The stabilizer's fields of the stored document (single or double integrator).
void describe_stabilizer(const json& body, const core::transform& t,
                         const core::design_options& options, bool second_order, json& doc) {
  if (!second_order) {
    const auto result = core::design_single(t, options);
    if (const auto* failure = std::get_if<core::no_stabilizer>(&result))
      throw no_stabilizer_error(*failure);
    const auto& s = std::get<core::designed_single>(result);
    doc.update(single_json(s.stabilizer.verified));
    doc["dynamics"] = "single";
    describe_design(s.stabilizer, options, doc);
    if (s.descent) {
      doc["descent"] = {{"start", s.descent->objective_start},
                        {"best_scaled_start", s.descent->objective_scaled},
                        {"value", s.descent->objective},
                        {"iterations", s.descent->iterations},
                        {"stopped_because", s.descent->stopped_because},
                        {"chain_start", chain_start_json(s.descent->chain)}};
    }
    if (s.assigned) {
      doc["assignment"] = {{"spectrum", options.spectrum},
                           {"residual", s.assigned->residual},
                           {"eigenvector_condition", s.assigned->condition},
                           {"starts_tried", s.assigned->starts_tried}};
    }
    doc["quality"] = quality_json(s.quality, options.effort_weight);
    return;
  }
  const auto result = core::design_double(t, options, field<std::optional<double>>(body, "gamma"));
  if (const auto* failure = std::get_if<core::no_stabilizer>(&result))
    throw no_stabilizer_error(*failure);
  const auto& s = std::get<core::designed_double>(result);
  doc.update(double_json(s.stabilizer.verified));
  doc["dynamics"] = "double";
  describe_design(s.stabilizer.d1, options, doc);
  doc["d2"] = s.stabilizer.d2;
  doc["gamma"] = s.stabilizer.gamma;
  doc["gamma_min"] = s.stabilizer.gamma_min;
  doc["quality"] = quality_json(s.quality, options.effort_weight);
}

// The design options of a request: field, rate, polish, pairing, objective,
// effort_weight and, for the assign objective, the spectrum.
core::design_options design_options_of(const json& body, int n, bool second_order) {
  core::design_options options;
  options.construction = stabilizer_options_of(body);
  read_pairing_choice(body, n, options.construction);
  read_objective(body, options);
  const bool assigning = options.objective == core::design_objective::assign;
  if (body.contains("spectrum") != assigning) {
    throw invalid_field("/spectrum",
                        "spectrum goes with \"objective\": \"assign\", and only there");
  }
  if (assigning) {
    if (body.contains("rate")) {
      throw invalid_field("/rate", "the assigned spectrum fixes the rate: give no rate");
    }
    options.spectrum = field<core::cvector>(body, "spectrum");
    if (options.spectrum.size() != n) {
      throw invalid_field("/spectrum", "spectrum has " + std::to_string(options.spectrum.size()) +
                                           " entries, the transform n = " + std::to_string(n));
    }
    if (!(options.spectrum.real().minCoeff() > 0.0)) {
      throw invalid_field("/spectrum", "every eigenvalue of a stabilizer has Re > 0");
    }
  }
  if (second_order && options.objective != core::design_objective::margin) {
    throw invalid_field("/objective",
                        "the lq, transient and assign objectives are defined for single "
                        "integrators; a double integrator's D1 uses margin");
  }
  return options;
}

// Admits the stabilizer's first attempt from the cost model, with what
// follows it whatever D is found (the design objective, the quality report,
// a double integrator's 2n×2n check), and arms the construction with the
// budget: the level D and the greedy search are admitted (or refused), with
// the same tail, when the construction comes to them.
core::design_options budgeted(core::design_options design, const compute_budget& budget,
                              const core::transform& t, bool second_order) {
  core::stabilizer_options& options = design.construction;
  const int n = t.size();
  const bool real = core::searches_in_real_arithmetic(t, options);
  const double tail = cost::design_objective(n, real, design.objective, options.rate.has_value()) +
                      cost::quality_report(n, second_order, real) +
                      (second_order ? cost::verification(n, true) : 0.0);
  const std::string after = " with the " + std::string(core::to_string(design.objective)) +
                            " objective and its quality report";
  // The first try's figure includes its verification.
  budget.admit(cost::stabilizer_first_try(n, real) + tail,
               "a stabilizer at n = " + std::to_string(n) + after);
  options.stop = budget.interrupt();
  options.before_levels = [&budget, tail, after](int agents, bool real_search) {
    budget.admit(cost::level_candidate(agents, real_search) + tail,
                 "the level stabilizer at n = " + std::to_string(agents) +
                     " (the unit-step D did not stabilize)" + after);
  };
  options.search_after_levels = [&budget, tail](int agents, bool real_search,
                                                core::search_kind kind) {
    return budget.affordable(cost::search(agents, real_search, kind) + tail);
  };
  options.before_search = [&budget, tail, after](int agents, bool real_search,
                                                 core::search_kind kind) {
    const bool greedy = kind == core::search_kind::greedy;
    budget.admit(cost::search(agents, real_search, kind) + tail,
                 std::string(greedy ? "the greedy" : "the component") +
                     " stabilizer search at n = " + std::to_string(agents) +
                     (agents > core::unit_step_first_above
                          ? greedy ? " (neither the unit-step, the level D nor the component "
                                     "search stabilized)"
                                   : " (neither the unit-step nor the level D stabilized)"
                          : "") +
                     after);
  };
  return design;
}

response create_stabilizer(store& db, const limits& bounds, const request& req) {
  const compute_budget budget(bounds, req.abandoned);  // reading the request counts too
  const json body = parse_object(req.body, bounds.max_json_depth);
  allow_only(body, {"transform", "transform_id", "dynamics", "field", "rate", "polish", "gamma",
                    "pairing", "objective", "effort_weight", "spectrum"});
  const resolved_transform t = resolve_transform(body, db, bounds);
  const bool second_order = wants_double(body);
  if (!second_order && body.contains("gamma")) {
    throw invalid_field("/gamma", "gamma needs \"dynamics\": \"double\"");
  }
  core::design_options options = design_options_of(body, t.transform.size(), second_order);
  options = budgeted(std::move(options), budget, t.transform, second_order);
  json doc = {{"transform", t.spec}};
  if (!t.id.empty()) doc["transform_id"] = t.id;
  budget.run([&] { describe_stabilizer(body, t.transform, options, second_order, doc); });
  return created("/api/v1/stabilizers", db.create("stabilizers", doc), doc);
}

response verify(store& db, const limits& bounds, const request& req) {
  const compute_budget budget(bounds, req.abandoned);  // reading the request counts too
  const json body = parse_object(req.body, bounds.max_json_depth);
  allow_only(body, {"transform", "transform_id", "d", "dynamics", "gamma", "d2", "pairing",
                    "effort_weight", "report"});
  const resolved_transform t = resolve_transform(body, db, bounds);
  const std::vector<int> pairing = explicit_pairing_of(body, t.transform.size());
  const double effort_weight = effort_weight_of(body);
  const bool report = field<std::optional<bool>>(body, "report").value_or(false);
  if (body.contains("effort_weight") && !report) {
    throw invalid_field("/effort_weight",
                        "effort_weight weighs the report's LQ cost: it needs "
                        "\"report\": true");
  }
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
  const int n = t.transform.size();
  const bool real = t.transform.is_real() && core::is_real(d);
  budget.admit(
      cost::verification(n, second_order) +
          (report ? cost::quality_report(n, second_order, real) : 0.0),
      "the verification at n = " + std::to_string(n) + (report ? " with its quality report" : ""));
  if (!second_order) {
    json out = budget.run([&] {
      json v = single_json(core::verify_single(inverse, d, pairing, budget.interrupt()));
      if (report) {
        v["quality"] = quality_json(
            core::assess_paired_single(inverse, d, pairing, {effort_weight, budget.interrupt()}),
            effort_weight);
      }
      return v;
    });
    out["pairing"] = pairing.empty() ? core::identity_pairing(n) : pairing;
    return json_response(200, out);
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
      const core::cvector sigma = core::paired_eigenvalues(inverse, d, pairing);
      if (!std::isfinite(core::gamma_min(sigma))) {
        throw invalid_field(
            "/d",
            "some eigenvalue of D1·P·inverse(Phi) (P the pairing) has Re <= 0: no gamma "
            "stabilizes this D1; give gamma or d2 to check one anyway");
      }
      g = core::default_gamma(sigma);
    }
    d2 = core::cvector(g * d);
  }
  json out = budget.run([&] {
    json v = double_json(core::verify_double(inverse, d, *d2, pairing, budget.interrupt()));
    if (report) {
      v["quality"] = quality_json(
          core::assess_paired_double(inverse, d, *d2, pairing, {effort_weight, budget.interrupt()}),
          effort_weight);
    }
    return v;
  });
  out["d2"] = *d2;
  out["pairing"] = pairing.empty() ? core::identity_pairing(n) : pairing;
  return json_response(200, out);
}

// A stabilizer stored before documents carried their pairing and quality
// report: the same D under today's names (eigenvalue_ratio; sigma_* for a
// double integrator's σ), the identity pairing and the margin objective it
// was made with, and its quality report computed now. nullopt when it is
// current already.
std::optional<json> upgraded_stabilizer(const json& doc, const limits& bounds) {
  if (doc.contains("quality") && doc.contains("pairing")) return std::nullopt;
  json out = doc;
  const bool second_order = doc.value("dynamics", std::string("single")) == "double";
  auto rename = [&out](const char* from, const char* to) {
    if (out.contains(from) && !out.contains(to)) {
      out[to] = out[from];
      out.erase(from);
    }
  };
  if (second_order) {
    rename("min_real_part", "sigma_min_real_part");
    rename("margin", "sigma_eigenvalue_ratio");
  } else {
    rename("margin", "eigenvalue_ratio");
    if (out.contains("min_real_part")) out["decay_rate"] = out["min_real_part"];
  }
  out["objective"] = "margin";
  try {
    const core::transform t = transform_from_spec(doc.at("transform"), bounds);
    const auto d = doc.at("d").get<core::cvector>();
    out["pairing"] = core::identity_pairing(t.size());
    out["quality"] = quality_json(
        second_order ? core::assess_double(t.inverse(), d, doc.at("d2").get<core::cvector>())
                     : core::assess_single(t.inverse(), d),
        1.0);
  } catch (const std::exception&) {
    // Left without a report; the renamed fields still serve every reader.
  }
  return out;
}

}  // namespace

std::vector<std::string> upgrade_stored_stabilizers(store& db, const limits& bounds) {
  return db.upgrade_documents(
      "stabilizers", [&bounds](const json& doc) { return upgraded_stabilizer(doc, bounds); });
}

void add_stabilizer_routes(router& r, store& db, const limits& bounds) {
  r.add("POST", "/api/v1/stabilizers", [&db, &bounds](const request& req, const path_params&) {
    return create_stabilizer(db, bounds, req);
  });
  r.add("POST", "/api/v1/stabilizers/verify",
        [&db, &bounds](const request& req, const path_params&) { return verify(db, bounds, req); });
  r.add("GET", "/api/v1/stabilizers/{id}", [&db](const request&, const path_params& p) {
    return stored_document(db, "stabilizers", p.at("id"));
  });
  add_stabilizer_view_routes(r, db, bounds);
}

}  // namespace formation::api::detail
