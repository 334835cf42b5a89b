#pragma once
// Transforms in JSON (the body of POST /api/v1/transforms, or an inline
// "transform"): {"kind":"jacobi","n":6,"masses":[…],"order":[…]},
// {"kind":"matrix","matrix":[[…]]} or {"kind":"paper_hexagon"}, each with
// optional "weights" and "name".
#include <optional>
#include <string>

#include "formation/api/json_codec.hpp"
#include "formation/api/limits.hpp"
#include "formation/core/interrupt.hpp"
#include "formation/core/transform.hpp"

namespace formation::api {

// The core transform a spec describes; errors name fields under base.
[[nodiscard]] core::transform transform_from_spec(const json& spec, const limits& bounds,
                                                  const std::string& base = "");

// The stored and returned document (without "id"): the spec, n, the
// matrix, its inverse and the analysis of Φ⁻¹, which asks `stop` (when it
// fires: core::interrupted).
[[nodiscard]] json transform_document(const json& spec, const core::transform& t,
                                      const core::interrupt& stop = {});
// What the list of transforms shows of a stored document (its id aside):
// kind, n and name when it has one; nullopt for a document without them.
[[nodiscard]] std::optional<json> transform_summary(const json& document);

}  // namespace formation::api
