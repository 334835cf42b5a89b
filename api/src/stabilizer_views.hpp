#pragma once
// Internal: the views of a stored stabilizer (stabilizer_views.cpp,
// transient_svg.cpp).
#include <optional>
#include <string>
#include <vector>

#include "formation/api/compute_budget.hpp"
#include "formation/api/http_types.hpp"
#include "formation/api/json_codec.hpp"
#include "formation/api/limits.hpp"
#include "formation/api/router.hpp"
#include "formation/api/store.hpp"
#include "formation/core/quality.hpp"

namespace formation::api::detail {

// What a stored stabilizer document says of its loop.
struct stored_gain {
  int n = 0;
  bool second_order = false;
  std::vector<int> pairing;  // σ (the identity for a document without one)
  core::cmatrix inverse;     // Φ⁻¹
  core::cvector d;           // D, or D₁
  std::optional<core::cvector> d2;
};
[[nodiscard]] stored_gain stored_gain_of(const json& doc, const limits& bounds);

// ?horizon= (default: where the report's a-priori bound falls to 1 %) and
// ?points= (default 201, at most --max-samples); 400 for anything else.
struct transient_request {
  double horizon = 0.0;
  int points = 0;
};
[[nodiscard]] transient_request transient_request_of(const json& doc, const std::string& query,
                                                     const limits& bounds);
// ‖e^{Ft}‖₂ of the stored loop, admitted by the cost model and run under the budget.
[[nodiscard]] core::transient_curve curve_of(const stored_gain& g, const transient_request& r,
                                             const compute_budget& budget);

// GET …/transient.svg: the curve of `id` and of up to seven stabilizers
// named in ?compare=id,id,… on one decade axis, over the first one's grid.
[[nodiscard]] response transient_svg_response(store& db, const limits& bounds, const request& req,
                                              const std::string& id);

void add_stabilizer_view_routes(router& r, store& db, const limits& bounds);

}  // namespace formation::api::detail
