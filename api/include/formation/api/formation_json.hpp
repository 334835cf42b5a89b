#pragma once
// Desired formations in JSON (docs/mathematics.md §5): {"points":[…]} or
// {"shape":{"kind":"regular_polygon","n":6,"side":2}} or
// {"shape":{"kind":"paper_hexagon","side":2}}, with optional "scale",
// "rotation" and "centroid":{"x":…,"y":…} as time functions. A time
// function is a number, {"kind":"linear","offset":c,"rate":k},
// {"kind":"sine","offset":c,"amplitude":b,"omega":w,"phase":p} or
// {"kind":"sum","terms":[…]}.
#include <string>

#include "formation/api/json_codec.hpp"
#include "formation/api/limits.hpp"
#include "formation/core/formation.hpp"

namespace formation::api {

[[nodiscard]] core::time_function time_function_from_json(const json& j,
                                                          const std::string& pointer);

[[nodiscard]] core::desired_formation formation_from_spec(const json& spec, const limits& bounds,
                                                          const std::string& base = "");

// The stored document (without "id"): the spec, n, the basis points and the
// desired positions at t = 0.
[[nodiscard]] json formation_document(const json& spec, const core::desired_formation& f);

}  // namespace formation::api
