#include "stabilizer_json.hpp"

#include <cmath>
#include <cstdint>
#include <string>

#include "formation/api/problem.hpp"
#include "formation/core/pairing.hpp"

namespace formation::api::detail {
namespace {

json finite_or_null(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

// An integer array (is_integer_array) read as σ, each entry range-checked
// before it is narrowed to int.
std::vector<int> permutation_of(const json& value, int n) {
  std::vector<int> sigma;
  bool in_range = value.size() == static_cast<std::size_t>(n);
  for (std::size_t k = 0; in_range && k < value.size(); ++k) {
    const json& v = value[k];
    in_range = v.is_number_unsigned() ? v.get<std::uint64_t>() < static_cast<std::uint64_t>(n)
                                      : v.get<std::int64_t>() >= 0 && v.get<std::int64_t>() < n;
    if (in_range) sigma.push_back(static_cast<int>(v.get<std::int64_t>()));
  }
  if (!in_range || !core::is_permutation(sigma, n)) {
    throw invalid_field("/pairing", "pairing must list each agent 0.." + std::to_string(n - 1) +
                                        " exactly once (coordinate k driven by agent pairing[k])");
  }
  return sigma;
}

bool is_integer_array(const json& value) {
  if (!value.is_array()) return false;
  for (const json& v : value) {
    if (!v.is_number_integer() && !v.is_number_unsigned()) return false;
  }
  return true;
}

}  // namespace

std::vector<int> explicit_pairing_of(const json& body, int n) {
  if (!body.contains("pairing")) return {};
  const json& value = body["pairing"];
  if (value == "given") return {};
  if (is_integer_array(value)) {
    std::vector<int> sigma = permutation_of(value, n);
    return core::is_identity(sigma) ? std::vector<int>{} : sigma;
  }
  throw invalid_field("/pairing",
                      "with the caller's d, pairing is \"given\" or a permutation of the agents "
                      "(\"matched\" is chosen by the server when it computes D)");
}

void read_pairing_choice(const json& body, int n, core::stabilizer_options& options) {
  if (!body.contains("pairing")) {
    options.pairing = core::pairing_choice::matched;  // the default (docs/stabilizers.md §5)
    return;
  }
  const json& value = body["pairing"];
  if (value == "given") {
    options.pairing = core::pairing_choice::given;
  } else if (value == "matched") {
    options.pairing = core::pairing_choice::matched;
  } else if (is_integer_array(value)) {
    options.pairing = core::pairing_choice::explicit_sigma;
    options.explicit_pairing = permutation_of(value, n);
  } else {
    throw invalid_field("/pairing",
                        "pairing must be \"given\", \"matched\" or a permutation of the agents");
  }
}

double effort_weight_of(const json& body) {
  const double r = field<std::optional<double>>(body, "effort_weight").value_or(1.0);
  if (!(std::isfinite(r) && r > 0.0)) {
    throw invalid_field("/effort_weight", "effort_weight must be a finite positive number");
  }
  return r;
}

std::optional<core::design_objective> objective_named(const std::string& name) {
  for (const auto objective : {core::design_objective::margin, core::design_objective::lq,
                               core::design_objective::transient, core::design_objective::assign}) {
    if (name == core::to_string(objective)) return objective;
  }
  return std::nullopt;
}

void read_objective(const json& body, core::design_options& options) {
  const auto name = field<std::optional<std::string>>(body, "objective").value_or("margin");
  const std::optional<core::design_objective> objective = objective_named(name);
  if (!objective) {
    throw invalid_field("/objective",
                        "objective must be \"margin\", \"lq\", \"transient\" or \"assign\"");
  }
  options.objective = *objective;
  if (options.objective != core::design_objective::margin && body.contains("polish")) {
    throw invalid_field("/polish", "polish belongs to the margin objective");
  }
  options.effort_weight = effort_weight_of(body);
}

json quality_json(const core::quality_report& q, double effort_weight) {
  json out = {{"decay_rate", q.decay_rate},
              {"certified_decay_rate", finite_or_null(q.certified_decay_rate)},
              {"transient_peak",
               {{"lower", q.peak.lower},
                {"upper", finite_or_null(q.peak.upper)},
                {"time", q.peak.time},
                {"bound", finite_or_null(q.peak.bound)},
                {"bound_rate", q.peak.bound_rate}}},
              {"effort_weight", effort_weight},
              {"lq_cost", finite_or_null(q.lq_cost)},
              {"lq_optimum", q.lq_optimum},
              {"lq_ratio", finite_or_null(q.lq_ratio)},
              {"stability_radius", q.stability_radius},
              {"relative_stability_radius", q.relative_stability_radius},
              {"delay_margin", q.delay_margin ? json(*q.delay_margin) : json(nullptr)},
              {"sampling_limit", q.sampling_limit ? json(*q.sampling_limit) : json(nullptr)},
              {"gain_norm", q.gain_norm},
              {"gain_spread", finite_or_null(q.gain_spread)}};
  if (!q.delay_margin) out["delay_margin_reason"] = q.delay_margin_reason;
  if (!q.sampling_limit) out["sampling_limit_reason"] = q.sampling_limit_reason;
  return out;
}

}  // namespace formation::api::detail
