#pragma once
// A sweep request (POST /api/v1/sweeps) read and checked: the simulation
// that every run varies, and how run i's body is made from it
// (docs/deployment.md, "Sweeps"). Each run's body is a plain POST
// /api/v1/simulations body, which a client can send on its own to see that
// run again.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "formation/api/json_codec.hpp"
#include "formation/api/limits.hpp"

namespace formation::api {

// NOLINTNEXTLINE(bugprone-exception-escape): see docs/testing.md, "Static analysis"
struct sweep_spec {
  json simulation;  // a POST /api/v1/simulations body
  // Either a grid, every combination of the values at the JSON pointers
  // (in the pointers' lexicographic order, the last varying fastest)...
  std::vector<std::pair<std::string, std::vector<double>>> grid;
  // ... or `count` runs from seeded random initial positions: run i's
  // /initial is {"random": {"seed": run_seed(seed, i), …}}.
  std::optional<std::int64_t> count;
  std::uint64_t seed = 1;
  // A run converged when its final error is below this.
  double convergence_threshold = 1e-3;
  // Each run is also stored as a simulation, with its trajectory (the
  // run's result names it: "simulation_id"); else only its result is kept.
  bool store_trajectories = false;

  [[nodiscard]] std::int64_t runs() const;

  struct run {
    json body;        // the run's POST /api/v1/simulations body
    json parameters;  // what varies: {"/pointer": value, …} or {"seed": s}
  };
  // Throws std::out_of_range for an index outside [0, runs()).
  [[nodiscard]] run make_run(std::int64_t index) const;

  // The request as stored, which sweep_from_request reads back.
  [[nodiscard]] json request() const;
};

// The seed of run `index` of a count sweep: splitmix64 of (seed, index),
// below 2⁵³ so that every JSON reader keeps it exact.
[[nodiscard]] std::uint64_t run_seed(std::uint64_t seed, std::int64_t index) noexcept;

// A 422 naming the field for anything malformed: not exactly one of grid and
// count, a pointer that is not one or leads through a non-container, a
// value that is not a finite number, more runs than bounds.max_sweep_runs.
// The simulation body itself is checked by building its first and last run
// (simulation_from_request), by the caller.
[[nodiscard]] sweep_spec sweep_from_request(const json& body, const limits& bounds);

}  // namespace formation::api
