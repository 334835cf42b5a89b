#pragma once
// The end-of-run part of the simulation summary (internal to simulate()).
#include "formation/core/simulation.hpp"

namespace formation::core::detail {

// Fills final and tail error, settling time, the per-agent shortfalls and
// the closing warnings from the samples and the counters already set;
// late_events: avoidance events in the last 10 % of the duration.
void finish_summary(const formation_dynamics& dynamics, const simulation_options& options,
                    long late_events, simulation_result& result);

}  // namespace formation::core::detail
