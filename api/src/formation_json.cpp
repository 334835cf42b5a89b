#include "formation/api/formation_json.hpp"

#include "formation/core/error.hpp"

namespace formation::api {
namespace {

double number(const json& object, const char* key, const std::string& pointer,
              double fallback = 0.0) {
  return field<std::optional<double>>(object, key, pointer).value_or(fallback);
}

}  // namespace

core::time_function time_function_from_json(const json& j, const std::string& pointer) {
  try {
    if (j.is_number()) return core::time_function::constant(detail::strict_get<double>(j, pointer));
    if (!j.is_object()) {
      throw invalid_field(pointer, "a time function is a number or an object with \"kind\"");
    }
    const auto kind = field<std::string>(j, "kind", pointer);
    if (kind == "constant") {
      allow_only(j, {"kind", "value"}, pointer);
      return core::time_function::constant(number(j, "value", pointer));
    }
    if (kind == "linear") {
      allow_only(j, {"kind", "offset", "rate"}, pointer);
      return core::time_function::linear(number(j, "offset", pointer), number(j, "rate", pointer));
    }
    if (kind == "sine") {
      allow_only(j, {"kind", "offset", "amplitude", "omega", "phase"}, pointer);
      return core::time_function::sine(number(j, "offset", pointer),
                                       number(j, "amplitude", pointer), number(j, "omega", pointer),
                                       number(j, "phase", pointer));
    }
    if (kind == "sum") {
      allow_only(j, {"kind", "terms"}, pointer);
      const auto found = j.find("terms");
      if (found == j.end() || !found->is_array()) {
        throw invalid_field(pointer + "/terms", "a sum needs an array \"terms\"");
      }
      std::vector<core::time_function> terms;
      for (std::size_t i = 0; i < found->size(); ++i) {
        terms.push_back(
            time_function_from_json((*found)[i], pointer + "/terms/" + std::to_string(i)));
      }
      return core::time_function::sum(std::move(terms));
    }
    throw invalid_field(pointer + "/kind",
                        "kind must be constant, linear, sine or sum, got \"" + kind + "\"");
  } catch (const core::precondition_error& e) {
    throw invalid_field(pointer, e.what());
  }
}

core::desired_formation formation_from_spec(const json& spec, const limits& bounds,
                                            const std::string& base) {
  if (!spec.is_object()) throw invalid_field(base, "a formation is a JSON object");
  allow_only(spec, {"points", "shape", "scale", "rotation", "centroid"}, base);
  const bool has_points = spec.contains("points");
  const bool has_shape = spec.contains("shape");
  if (has_points == has_shape) {
    throw invalid_field(base + "/points", "give exactly one of \"points\" and \"shape\"");
  }
  auto function_or = [&](const char* key, const core::time_function& fallback) {
    const auto found = spec.find(key);
    if (found == spec.end() || found->is_null()) return fallback;
    return time_function_from_json(*found, base + "/" + key);
  };
  core::cvector basis;
  core::time_function scale = core::time_function::constant(1.0);
  core::time_function cx;
  core::time_function cy;
  try {
    if (has_points) {
      basis = field<core::cvector>(spec, "points", base);
    } else {
      const std::string shape_base = base + "/shape";
      const json& shape = spec["shape"];
      if (!shape.is_object()) throw invalid_field(shape_base, "a shape is a JSON object");
      const auto kind = field<std::string>(shape, "kind", shape_base);
      if (kind == "regular_polygon") allow_only(shape, {"kind", "n", "side"}, shape_base);
      if (kind == "paper_hexagon") allow_only(shape, {"kind", "side"}, shape_base);
      const double side = field<std::optional<double>>(shape, "side", shape_base).value_or(1.0);
      if (kind == "regular_polygon") {
        const int n = field<int>(shape, "n", shape_base);
        if (n > bounds.max_agents) {
          throw invalid_field(shape_base + "/n",
                              "n exceeds the limit of " + std::to_string(bounds.max_agents));
        }
        try {
          basis = core::desired_formation::regular_polygon(n, side).basis_points();
        } catch (const core::precondition_error& e) {
          throw invalid_field(shape_base + json_pointer(e.field()), e.what());
        }
      } else if (kind == "paper_hexagon") {
        try {
          const core::desired_formation paper = core::desired_formation::paper_hexagon(side);
          basis = paper.basis_points();
          scale = paper.scale();
          cx = paper.centroid_x();
          cy = paper.centroid_y();
        } catch (const core::precondition_error& e) {
          throw invalid_field(shape_base + json_pointer(e.field()), e.what());
        }
      } else {
        throw invalid_field(shape_base + "/kind",
                            "kind must be \"regular_polygon\" or \"paper_hexagon\"");
      }
    }
    if (basis.size() > bounds.max_agents) {
      throw invalid_field(base + "/points", "more points than the limit of " +
                                                std::to_string(bounds.max_agents) + " agents");
    }
    json centroid = spec.value("centroid", json::object());
    if (!centroid.is_object())
      throw invalid_field(base + "/centroid", "centroid is {\"x\":…, \"y\":…}");
    allow_only(centroid, {"x", "y"}, base + "/centroid");
    if (centroid.contains("x")) cx = time_function_from_json(centroid["x"], base + "/centroid/x");
    if (centroid.contains("y")) cy = time_function_from_json(centroid["y"], base + "/centroid/y");
    return {basis, function_or("scale", scale), function_or("rotation", {}), cx, cy};
  } catch (const core::precondition_error& e) {
    throw invalid_field(base + json_pointer(e.field()), e.what());
  }
}

json formation_document(const json& spec, const core::desired_formation& f) {
  return {{"spec", spec},
          {"n", f.size()},
          {"basis_points", f.basis_points()},
          {"positions_at_0", f.desired(0.0).position}};
}

}  // namespace formation::api
