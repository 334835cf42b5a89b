#pragma once
// Internal: the JSON of stabilizer requests and results shared by the
// stabilizer and simulation routes — the pairing, the objective and the
// quality report (docs/stabilizers.md).
#include <optional>
#include <string>
#include <vector>

#include "formation/api/json_codec.hpp"
#include "formation/core/quality.hpp"
#include "formation/core/stabilizer.hpp"
#include "formation/core/stabilizer_design.hpp"

namespace formation::api::detail {

// body["pairing"] for gains the caller gives: absent or "given" (empty: the
// identity) or an explicit permutation of 0..n−1. "matched" is refused there:
// it is chosen by the server's construction.
[[nodiscard]] std::vector<int> explicit_pairing_of(const json& body, int n);

// body["pairing"] for a stabilizer the server computes: "given", "matched"
// or an explicit permutation, into the construction's options; absent, the
// default "matched" (docs/stabilizers.md §5).
void read_pairing_choice(const json& body, int n, core::stabilizer_options& options);

// body["objective"] ("margin", "lq", "transient", "assign"; default margin) and
// body["effort_weight"] (> 0, default 1) into the design options; polish
// beside an objective other than margin is a 422.
void read_objective(const json& body, core::design_options& options);

// The objective of that name ("margin", "lq", "transient", "assign"), if any.
[[nodiscard]] std::optional<core::design_objective> objective_named(const std::string& name);

// r of the LQ cost: body["effort_weight"], finite and > 0, default 1.
[[nodiscard]] double effort_weight_of(const json& body);

// The quality report; figures that are infinite (an unstable loop) are null.
[[nodiscard]] json quality_json(const core::quality_report& q, double effort_weight);

}  // namespace formation::api::detail
