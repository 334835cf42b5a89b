#pragma once
// What a sweep's runs add up to (GET /api/v1/sweeps/{id}): how many
// converged, collided or failed, and the distributions of the minimum
// distance, the settling time and the final error. Computed from the
// recorded results read in run-index order, and from order statistics and
// integer counts only, so that it never depends on which server computed
// which run, nor in which order.
#include <optional>
#include <string>
#include <vector>

#include "formation/api/json_codec.hpp"
#include "formation/core/simulation.hpp"

namespace formation::api {

// A run's recorded result: its index, what varied, how it ended and its
// summary's figures ("converged": final error below the threshold).
[[nodiscard]] json sweep_run_result(std::int64_t index, const json& parameters,
                                    const core::simulation_summary& summary, double wall_time_ms,
                                    double convergence_threshold);
// The result of a run that did not simulate: its status ("failed") and why.
[[nodiscard]] json sweep_run_failure(std::int64_t index, const json& parameters,
                                     const std::string& status, const std::string& detail);

// The value at nearest rank ⌈p·n⌉ of `sorted` (ascending, not empty), for p
// in (0, 1].
[[nodiscard]] double nearest_rank(const std::vector<double>& sorted, double p);

// The aggregate of `results` (recorded runs, by index).
[[nodiscard]] json sweep_aggregate(const std::vector<json>& results);

}  // namespace formation::api
