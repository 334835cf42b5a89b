#include "formation/api/transform_json.hpp"

#include <cmath>

#include "formation/core/error.hpp"
#include "formation/core/transform_analysis.hpp"

namespace formation::api {
namespace {

std::string kind_name(core::transform_kind kind) {
  switch (kind) {
    case core::transform_kind::jacobi:
      return "jacobi";
    case core::transform_kind::paper_hexagon:
      return "paper_hexagon";
    case core::transform_kind::matrix:
      return "matrix";
  }
  return "matrix";
}

void check_agents(int n, const limits& bounds, const std::string& pointer) {
  if (n > bounds.max_agents) {
    throw invalid_field(pointer, "n = " + std::to_string(n) + " exceeds the limit of " +
                                     std::to_string(bounds.max_agents) + " agents");
  }
}

// Before the matrix is decoded: its rows and the first row's length within
// the agent limit (the decoder checks that every row has that length).
void check_matrix_size(const json& spec, const limits& bounds, const std::string& pointer) {
  const auto found = spec.find("matrix");
  if (found == spec.end() || !found->is_array()) return;  // the decoder names what is wrong
  const std::size_t rows = found->size();
  const std::size_t cols = rows > 0 && (*found)[0].is_array() ? (*found)[0].size() : 0;
  const auto most = static_cast<std::size_t>(bounds.max_agents);
  if (rows > most || cols > most) {
    throw invalid_field(pointer, "a " + std::to_string(rows) + " x " + std::to_string(cols) +
                                     " matrix exceeds the limit of " +
                                     std::to_string(bounds.max_agents) + " agents");
  }
}

}  // namespace

core::transform transform_from_spec(const json& spec, const limits& bounds,
                                    const std::string& base) {
  if (!spec.is_object()) throw invalid_field(base, "a transform is a JSON object");
  const auto kind = field<std::string>(spec, "kind", base);
  (void)field<std::optional<std::string>>(spec, "name", base);  // a string when given
  auto with_weights = [&](core::transform t) {
    if (const auto weights = field<std::optional<core::cvector>>(spec, "weights", base)) {
      try {
        return t.with_weights(*weights);
      } catch (const core::precondition_error& e) {
        throw invalid_field(base + json_pointer(e.field()), e.what());
      }
    }
    return t;
  };
  try {
    if (kind == "jacobi") {
      allow_only(spec, {"kind", "n", "masses", "order", "weights", "name"}, base);
      const int n = field<int>(spec, "n", base);
      check_agents(n, bounds, base + "/n");
      const auto masses = field<std::optional<std::vector<double>>>(spec, "masses", base);
      const auto order = field<std::optional<std::vector<int>>>(spec, "order", base);
      return with_weights(core::transform::jacobi(n, masses.value_or(std::vector<double>{}),
                                                  order.value_or(std::vector<int>{})));
    }
    if (kind == "paper_hexagon") {
      allow_only(spec, {"kind", "weights", "name"}, base);
      return with_weights(core::transform::paper_hexagon());
    }
    if (kind == "matrix") {
      allow_only(spec, {"kind", "matrix", "weights", "name"}, base);
      check_matrix_size(spec, bounds, base + "/matrix");
      return with_weights(core::transform::from_matrix(field<core::cmatrix>(spec, "matrix", base)));
    }
  } catch (const core::precondition_error& e) {
    throw invalid_field(base + json_pointer(e.field()), e.what());
  }
  throw invalid_field(
      base + "/kind",
      "kind must be \"jacobi\", \"matrix\" or \"paper_hexagon\", got \"" + kind + "\"");
}

namespace {

// The matched pairing and what it gains on the diagonal the stabilizer's
// construction starts from (docs/stabilizers.md §1); −∞ (a zero on the
// diagonal) is null.
json pairing_json(const core::transform_analysis& a) {
  const auto finite_or_null = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  return {{"matched", a.matched_pairing.empty() ? json(nullptr) : json(a.matched_pairing)},
          {"log_diagonal_product",
           {{"given", finite_or_null(a.given_diagonal.log_product)},
            {"matched", finite_or_null(a.matched_diagonal.log_product)}}},
          {"smallest_diagonal",
           {{"given", a.given_diagonal.smallest_relative},
            {"matched", a.matched_diagonal.smallest_relative}}}};
}

}  // namespace

json transform_document(const json& spec, const core::transform& t, const core::interrupt& stop) {
  const core::transform_analysis a = core::analyze(t, stop);
  json doc = {{"spec", spec},
              {"kind", kind_name(t.kind())},
              {"n", t.size()},
              {"matrix", t.matrix()},
              {"inverse", t.inverse()},
              {"leading_minors", a.leading_minors},
              {"leading_minors_vanish", a.leading_minors_vanish},
              {"eigenvalues", a.inverse_eigenvalues},
              {"condition_number", a.condition_number}};
  if (spec.contains("name")) doc["name"] = spec["name"];
  if (t.kind() == core::transform_kind::jacobi) {
    doc["masses"] = t.masses();
    doc["order"] = t.order();
  }
  if (a.nested_ordering) doc["nested_ordering"] = *a.nested_ordering;
  doc["pairing"] = pairing_json(a);
  return doc;
}

std::optional<json> transform_summary(const json& document) {
  if (!document.contains("kind") || !document.contains("n")) return std::nullopt;
  json out = {{"kind", document["kind"]}, {"n", document["n"]}};
  if (document.contains("name")) out["name"] = document["name"];
  return out;
}

}  // namespace formation::api
