#include "formation/api/simulation_json.hpp"

#include <cmath>
#include <sstream>

#include "formation/api/formation_json.hpp"
#include "formation/api/json_text.hpp"
#include "formation/core/double_integrator.hpp"
#include "formation/core/error.hpp"
#include "formation/core/stabilizer.hpp"
#include "formation/core/verification.hpp"
#include "responses.hpp"
#include "stabilizer_json.hpp"

namespace formation::api {
namespace {

struct gains {
  core::cvector d;
  std::optional<core::cvector> d2;
  double min_real_part = 0.0;  // of eig(DPΦ⁻¹), as the stabilizer verified it
  std::vector<int> pairing;    // σ: coordinate k driven by agent σ[k]; empty for the identity
};

std::string one_of(const json& body, const char* key, std::initializer_list<const char*> allowed) {
  const auto value = field<std::optional<std::string>>(body, key);
  if (!value) return *allowed.begin();
  for (const char* a : allowed) {
    if (*value == a) return *value;
  }
  std::string list;
  for (const char* a : allowed) list += (list.empty() ? "\"" : ", \"") + std::string(a) + "\"";
  throw invalid_field(std::string("/") + key, std::string(key) + " must be one of " + list);
}

// The caller's own d (and d2, or gamma: D₂ = γD₁), simulated as given,
// stable or not, so that an unstable choice can be watched diverging; their
// verification (asking `stop`) is recorded beside them.
gains callers_gains(const json& body, const core::transform& t, bool second_order,
                    const core::interrupt& stop, json& description) {
  // These shape a stabilizer the server computes only.
  for (const char* key : {"rate", "polish", "objective", "effort_weight"}) {
    if (body.contains(key)) {
      throw invalid_field(
          std::string("/") + key,
          std::string(key) + " is for a stabilizer the server computes; d is run as given");
    }
  }
  const core::cvector d = field<core::cvector>(body, "d");
  const auto n = static_cast<Eigen::Index>(t.size());
  const auto check_size = [n](const core::cvector& v, const char* pointer) {
    if (v.size() != n) {
      throw invalid_field(pointer, std::string(pointer + 1) + " has " + std::to_string(v.size()) +
                                       " entries; the transform has n = " + std::to_string(n));
    }
  };
  check_size(d, "/d");
  const std::vector<int> pairing = detail::explicit_pairing_of(body, t.size());
  if (!pairing.empty()) description["pairing"] = pairing;
  if (!second_order) {
    if (body.contains("d2")) throw invalid_field("/d2", "d2 is for double integrators");
    const core::single_verification v = pairing.empty()
                                            ? core::verify_single(t.inverse(), d, stop)
                                            : core::verify_single(t.inverse(), d, pairing, stop);
    description["stable"] = v.stable;
    return {d, std::nullopt, v.min_real_part, pairing};
  }
  core::cvector d2;
  if (body.contains("d2")) {
    if (body.contains("gamma")) throw invalid_field("/gamma", "give d2 or gamma, not both");
    d2 = field<core::cvector>(body, "d2");
    check_size(d2, "/d2");
  } else if (const auto gamma = field<std::optional<double>>(body, "gamma")) {
    d2 = *gamma * d;
  } else {
    throw invalid_field("/d2", "a double integrator with d needs d2 or gamma");
  }
  const core::double_verification v = pairing.empty()
                                          ? core::verify_double(t.inverse(), d, d2, stop)
                                          : core::verify_double(t.inverse(), d, d2, pairing, stop);
  description["stable"] = v.stable;
  description["decay_rate"] = v.decay_rate;
  if (v.gamma_min) description["gamma_min"] = *v.gamma_min;
  return {d, d2, v.min_real_part, pairing};
}

// The caller's gains, a stored stabilizer, or one computed for this run:
// with the defaults of POST /stabilizers (matched pairing, margin,
// unpolished: docs/stabilizers.md §5) at rate 1. Their search and checks
// ask `stop`.
gains gains_for(const json& body, const core::transform& t, bool second_order,
                const std::optional<json>& stored, const core::interrupt& stop, json& description) {
  if (body.contains("d2") && !body.contains("d")) throw invalid_field("/d2", "d2 goes with d");
  if (body.contains("d")) {
    if (stored) throw invalid_field("/d", "give d or stabilizer_id, not both");
    return callers_gains(body, t, second_order, stop, description);
  }
  if (stored) {
    if ((stored->at("dynamics") == "double") != second_order) {
      throw invalid_field("/stabilizer_id", "the stabilizer is for the other dynamics");
    }
    // The stored D is run as it was computed.
    for (const char* key : {"rate", "polish", "gamma", "pairing", "objective", "effort_weight"}) {
      if (body.contains(key)) {
        throw invalid_field(std::string("/") + key,
                            std::string(key) +
                                " shapes a stabilizer the server computes; the stored one is run "
                                "as it was computed");
      }
    }
    description["stabilizer_id"] = stored->at("id");
    gains g{stored->at("d").get<core::cvector>(), std::nullopt,
            stored->at(second_order ? "sigma_min_real_part" : "min_real_part").get<double>(),
            stored->value("pairing", std::vector<int>{})};
    if (second_order) g.d2 = stored->at("d2").get<core::cvector>();
    return g;
  }
  core::design_options design;
  core::stabilizer_options& options = design.construction;
  options.rate = field<std::optional<double>>(body, "rate").value_or(1.0);
  options.polish = field<std::optional<bool>>(body, "polish").value_or(false);
  options.stop = stop;
  design.assess = false;  // the run needs the gain only
  detail::read_pairing_choice(body, t.size(), options);
  detail::read_objective(body, design);
  if (design.objective == core::design_objective::assign) {
    throw invalid_field("/objective",
                        "a simulation's own stabilizer is designed for margin, lq "
                        "or transient; assign a spectrum through /stabilizers");
  }
  if (second_order && design.objective != core::design_objective::margin) {
    throw invalid_field("/objective", "a double integrator's D1 uses the margin objective");
  }
  if (!second_order) {
    const auto result = core::design_single(t, design);
    if (const auto* failure = std::get_if<core::no_stabilizer>(&result)) {
      throw detail::no_stabilizer_error(*failure);
    }
    const auto& s = std::get<core::designed_single>(result).stabilizer;
    description["objective"] = std::string(core::to_string(design.objective));
    return {s.d, std::nullopt, s.verified.min_real_part, s.pairing};
  }
  core::double_options d_options;
  d_options.single = options;
  d_options.gamma = field<std::optional<double>>(body, "gamma");
  const auto result = core::stabilize_double(t, d_options);
  if (const auto* failure = std::get_if<core::no_stabilizer>(&result)) {
    throw detail::no_stabilizer_error(*failure);
  }
  const auto& s = std::get<core::double_stabilizer>(result);
  return {s.d1.d, s.d2, s.verified.min_real_part, s.d1.pairing};
}

core::initial_condition initial_of(const json& body, int n, double min_separation) {
  const json initial = body.value("initial", json::object());
  if (!initial.is_object()) throw invalid_field("/initial", "initial is a JSON object");
  allow_only(initial, {"positions", "velocities", "random"}, "/initial");
  if (initial.contains("positions")) {
    if (initial.contains("random")) {
      throw invalid_field("/initial/random", "give positions or random, not both");
    }
    return {field<core::cvector>(initial, "positions", "/initial"),
            field<std::optional<core::cvector>>(initial, "velocities", "/initial")};
  }
  if (initial.contains("velocities")) {
    throw invalid_field("/initial/velocities", "velocities go with positions");
  }
  const json random = initial.value("random", json::object());
  if (!random.is_object()) throw invalid_field("/initial/random", "random is a JSON object");
  allow_only(random, {"seed", "radius"}, "/initial/random");
  const auto seed = field<std::optional<std::uint64_t>>(random, "seed", "/initial/random");
  const double radius = field<std::optional<double>>(random, "radius", "/initial/random")
                            .value_or(std::max(3.0, std::sqrt(static_cast<double>(n))));
  try {
    return {core::random_positions(n, seed.value_or(1), radius, min_separation), std::nullopt};
  } catch (const core::precondition_error& e) {
    // min_separation comes from the avoidance radius, not from the request
    throw invalid_field(e.field() == "radius" ? "/initial/random/radius" : "/initial/random",
                        e.what());
  }
}

}  // namespace

simulation_setup simulation_from_request(const json& body, store& db, const limits& bounds,
                                         const core::interrupt& stop) {
  if (!body.is_object()) throw invalid_field("", "a simulation request is a JSON object");
  allow_only(body, {"transform",
                    "transform_id",
                    "formation",
                    "formation_id",
                    "stabilizer_id",
                    "dynamics",
                    "avoidance",
                    "d",
                    "d2",
                    "gamma",
                    "rate",
                    "polish",
                    "pairing",
                    "objective",
                    "effort_weight",
                    "domain",
                    "method",
                    "duration",
                    "sample_interval",
                    "tolerance",
                    "fixed_step",
                    "collision_radius",
                    "initial"});
  json description;
  // The stabilizer's own transform when only stabilizer_id is given.
  std::optional<json> stored_stabilizer;
  if (const auto id = field<std::optional<std::string>>(body, "stabilizer_id")) {
    stored_stabilizer = db.get("stabilizers", *id);
    if (!stored_stabilizer)
      throw invalid_field("/stabilizer_id", "no stabilizer with id \"" + *id + "\"");
    (*stored_stabilizer)["id"] = *id;
  }
  json transform_source = body;
  if (stored_stabilizer && !body.contains("transform") && !body.contains("transform_id")) {
    transform_source = {{"transform", stored_stabilizer->at("transform")}};
  }
  const detail::resolved_transform t = detail::resolve_transform(transform_source, db, bounds);
  if (stored_stabilizer && stored_stabilizer->at("transform") != t.spec) {
    throw invalid_field("/stabilizer_id", "the stabilizer was computed for another transform");
  }
  description["transform"] = t.spec;
  if (!t.id.empty()) description["transform_id"] = t.id;

  json formation_spec;
  if (const auto id = field<std::optional<std::string>>(body, "formation_id")) {
    const std::optional<json> doc = db.get("formations", *id);
    if (!doc) throw invalid_field("/formation_id", "no formation with id \"" + *id + "\"");
    formation_spec = doc->at("spec");
    description["formation_id"] = *id;
  } else if (body.contains("formation")) {
    formation_spec = body["formation"];
  } else {
    throw invalid_field("/formation", "\"formation_id\" or \"formation\" is required");
  }
  description["formation"] = formation_spec;
  core::desired_formation desired = formation_from_spec(formation_spec, bounds, "/formation");

  const std::string dynamics = one_of(body, "dynamics", {"single", "double"});
  const bool second_order = dynamics == "double";
  std::optional<core::avoidance_radii> radii;
  if (body.contains("avoidance") && !body["avoidance"].is_null()) {
    const json& a = body["avoidance"];
    radii.emplace(avoidance_from_json(a, "/avoidance"));
    description["avoidance"] = a;
  }
  const gains g = gains_for(body, t.transform, second_order, stored_stabilizer, stop, description);
  description["d"] = g.d;
  if (!g.pairing.empty() && !description.contains("pairing")) description["pairing"] = g.pairing;
  if (g.d2) description["d2"] = *g.d2;
  description[second_order ? "sigma_min_real_part" : "min_real_part"] = g.min_real_part;
  description["dynamics"] = dynamics;

  core::simulation_options options;
  options.domain = one_of(body, "domain", {"z", "xi"}) == "xi" ? core::simulation_domain::xi
                                                               : core::simulation_domain::z;
  options.method = one_of(body, "method", {"dormand_prince", "rk4"}) == "rk4"
                       ? core::integration_method::rk4
                       : core::integration_method::dormand_prince;
  options.duration = field<std::optional<double>>(body, "duration").value_or(10.0);
  options.sample_interval = field<std::optional<double>>(body, "sample_interval").value_or(0.1);
  const double tolerance = field<std::optional<double>>(body, "tolerance").value_or(1e-8);
  options.absolute_tolerance = options.relative_tolerance = tolerance;
  options.fixed_step = field<std::optional<double>>(body, "fixed_step").value_or(1e-3);
  options.collision_radius = field<std::optional<double>>(body, "collision_radius");
  options.max_steps = bounds.max_steps;
  options.max_samples = bounds.max_samples;
  for (const char* key : {"domain", "method", "duration", "sample_interval", "tolerance"}) {
    if (body.contains(key)) description[key] = body[key];
  }
  const double separation = radii ? 1.5 * radii->avoidance() : 0.1;
  core::initial_condition initial = initial_of(body, t.transform.size(), separation);
  try {
    simulation_setup setup{
        core::formation_dynamics(t.transform, g.d, std::move(desired), radii, g.d2, g.pairing),
        std::move(initial), options, std::move(description)};
    core::validate_simulation(setup.dynamics, setup.initial, setup.options);
    return setup;
  } catch (const core::precondition_error& e) {
    throw invalid_field(json_pointer(e.field()), e.what());
  }
}

core::avoidance_radii avoidance_from_json(const json& avoidance, const std::string& base) {
  if (!avoidance.is_object()) throw invalid_field(base, "avoidance is a JSON object");
  allow_only(avoidance, {"detection_radius", "avoidance_radius"}, base);
  const auto detection = field<double>(avoidance, "detection_radius", base);
  const auto radius = field<double>(avoidance, "avoidance_radius", base);
  try {
    return core::avoidance_radii(detection, radius);
  } catch (const core::precondition_error& e) {
    const std::string& name = e.field();
    throw invalid_field(name == "detection"   ? base + "/detection_radius"
                        : name == "avoidance" ? base + "/avoidance_radius"
                                              : base,
                        e.what());
  }
}

json summary_json(const core::simulation_summary& s) {
  json off = json::array();
  for (const core::agent_shortfall& a : s.off_goal) {
    off.push_back({{"agent", a.agent}, {"distance", a.distance}, {"reason", a.reason}});
  }
  json out = {
      {"final_error", s.final_error},
      {"tail_error", s.tail_error},
      {"settling_time", s.settling_time ? json(*s.settling_time) : json(nullptr)},
      {"min_distance", std::isfinite(s.min_distance) ? json(s.min_distance) : json(nullptr)},
      {"min_distance_time", s.min_distance_time},
      {"collisions", s.collisions},
      {"avoidance_events", s.avoidance_events},
      {"steps", s.steps},
      {"rejected_steps", s.rejected_steps},
      {"barrier_rejections", s.barrier_rejections},
      {"stop", std::string(core::to_string(s.stop))},
      {"off_goal", std::move(off)},
      {"warnings", s.warnings}};
  return out;
}

}  // namespace formation::api
