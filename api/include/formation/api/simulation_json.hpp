#pragma once
// Simulations in JSON: the request of POST /api/v1/simulations mapped to the
// core's dynamics, initial condition and options, and the result mapped to
// the stored summary and trajectory.
#include <string>

#include "formation/api/json_codec.hpp"
#include "formation/api/limits.hpp"
#include "formation/api/store.hpp"
#include "formation/core/simulation.hpp"

namespace formation::api {

// Everything simulate() needs, resolved from a request body (transform and
// formation by id or inline, the stabilizer by id or computed).
struct simulation_setup {
  core::formation_dynamics dynamics;
  core::initial_condition initial;
  core::simulation_options options;
  json description;  // what was run: the resolved specs, d (and d2), options
};

// The stabilizer computed for the run (no "d", no "stabilizer_id") and the
// check of the caller's own d ask `stop`: when it fires they throw
// core::interrupted.
[[nodiscard]] simulation_setup simulation_from_request(const json& body, store& db,
                                                       const limits& bounds,
                                                       const core::interrupt& stop = {});

[[nodiscard]] json summary_json(const core::simulation_summary& s);

// {"detection_radius": R, "avoidance_radius": r} at JSON pointer `base`; a
// pair the core refuses is a 422 naming the field it refuses.
[[nodiscard]] core::avoidance_radii avoidance_from_json(const json& avoidance,
                                                        const std::string& base);

}  // namespace formation::api
