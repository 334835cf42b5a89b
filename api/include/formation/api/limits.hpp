#pragma once
// Limits on what one request may ask for; the server's flags set them.
#include <cstddef>

namespace formation::api {

struct limits {
  int max_agents = 1000;                 // n of a transform
  std::size_t max_body_bytes = 8 << 20;  // enforced by the transport
  long max_steps = 2'000'000;            // per simulation
  long max_samples = 200'000;            // per simulation
  int max_concurrent_simulations = 4;    // POSTed runs computing at once
  // Live streams running at once. Paced streams are mostly idle, waiting on
  // their pacer, so this is far above max_concurrent_simulations.
  int max_live_runs = 256;
  // Computing time of one request: a synchronous handler, a 202 run or a
  // live stream (whose paced waiting does not count). Reached: the
  // computation is interrupted (docs/security.md, "Compute budgets").
  double max_compute_seconds = 30.0;
  // How many times faster than the reference machine of the cost model
  // (compute_budget.hpp) this one is: estimates are divided by it.
  double compute_speed = 1.0;
  // agents × integrator steps (accepted and rejected) of one simulation.
  long max_agent_steps = 200'000'000;
  // samples × agents of one simulation: each costs about 48 bytes held and
  // up to 144 bytes of trajectory text while it is stored.
  long max_sample_agents = 2'000'000;
  // samples × agents all running simulations (POSTed and live) may hold at
  // once, each reserving what its duration gives when it starts: the bound
  // on the memory of samples (about 64 bytes each, docs/security.md).
  long max_held_sample_agents = 30'000'000;
  // A simulation still running after this answers 202 and goes on in the
  // background (GET shows its progress, DELETE cancels it).
  long sync_budget_ms = 2000;
  // Runs of one sweep (POST /api/v1/sweeps); each queued run is a row.
  long max_sweep_runs = 10'000;
  // Threads of this server computing sweep runs, one run each (0: none).
  int sweep_workers = 1;
  int page_size = 50;  // default and maximum list page
  static constexpr int max_page_size = 500;
  // Arrays and objects nested in one client JSON text (a request body, a
  // stream message, ?start=); the top-level object is level 1. Deeper text
  // is refused while it is parsed (docs/security.md, "JSON input").
  int max_json_depth = 64;
  // The flag's ceiling: stored documents nest a request a few levels deeper,
  // and SQLite's JSON functions refuse documents nested deeper than 2000
  // levels (1000 from SQLite 3.45).
  static constexpr int max_json_depth_ceiling = 512;
};

}  // namespace formation::api
