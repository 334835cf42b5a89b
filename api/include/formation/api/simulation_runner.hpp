#pragma once
// The one runner of simulations, for POST /api/v1/simulations and live
// streams alike: it takes the run's slot (POSTed runs against
// limits::max_concurrent_simulations, live streams against
// limits::max_live_runs), applies the per-run limits (agent-steps,
// samples × agents), stores the "running" document, runs the body on a job
// thread under a compute budget, times it, stores the outcome or the
// failure (a run the shutdown stops: "interrupted"; one its client cancels:
// "cancelled"), and hands the stored document back (job::document, and the
// `finished` callback) without reading it again.
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "formation/api/admission.hpp"
#include "formation/api/compute_budget.hpp"
#include "formation/api/json_codec.hpp"
#include "formation/api/limits.hpp"
#include "formation/api/simulation_jobs.hpp"
#include "formation/api/simulation_json.hpp"
#include "formation/api/store.hpp"

namespace formation::api {

// The "detail" of a run stored "interrupted": stopped by the server's
// shutdown (simulation_jobs::stop_cause::shutdown), or found "running" at
// start-up (service::mark_interrupted_runs).
inline constexpr std::string_view interrupted_run_detail =
    "the server stopped while this simulation was running";

// The per-run limits of simulation_runner::apply_limits, for runs that do
// not go through a runner (a sweep's).
void apply_run_limits(simulation_setup& setup, const limits& bounds);

class simulation_runner {
 public:
  // What a run's body produced: the result to store, and fields the stored
  // document gets beside the usual ones (a stream's "segments").
  struct output {
    core::simulation_result result;
    json extra = json::object();
  };
  // The body runs on the job's thread. `budget` is the run's: its
  // interrupt() for the core's options (fires on the deadline, and on a
  // cancel before the first sample); `job.cancel` asks a running
  // integration to stop at its next sample, keeping what was computed.
  struct context {
    simulation_jobs::job& job;
    compute_budget& budget;
    core::interrupt stop;   // for core::simulation_options::stop
    bool sampling = false;  // set by started()
    // Call at every sample the body sees: from then on a cancel stops the
    // run through the callbacks (partial result) instead of the interrupt.
    void started() { sampling = true; }
    // For core::simulation_options::sample_sink: the run's trajectory is
    // stored as it goes, a chunk at a time (trajectory_store.hpp).
    std::function<void(const core::simulation_sample&)> sink = {};
  };
  using body_fn = std::function<output(context&)>;
  // The stored document, and the problem when the run failed.
  using finished_fn = std::function<void(const json& document, const std::optional<api_error>&)>;

  simulation_runner(store& db, const limits& bounds, admission& slots, simulation_jobs& jobs);

  // Admission of a simulation request before its setup is built (reading
  // n from the body or the stored transform): samples × agents over
  // limits::max_sample_agents is a 422; the stabilizer the server computes
  // for it (no "d", no "stabilizer_id") is built inside the setup, under the
  // request's interrupt but with no admission of its own, so its worst case
  // (the greedy search) must fit `budget`, or a 422 too-costly points at
  // POST /api/v1/stabilizers (whose search is admitted step by step). What
  // this cannot read is left to the setup's 422s.
  void admit(const json& body, const compute_budget& budget) const;

  // Checks a setup against the per-run limits: a 422 when samples × agents
  // exceed limits::max_sample_agents; the integrator's step limit lowered to
  // limits::max_agent_steps / n. Call before anything is built from it.
  void apply_limits(simulation_setup& setup) const;

  struct started_run {
    std::string id;
    std::shared_ptr<simulation_jobs::job> job;
  };
  // Takes the slot (503 with Retry-After when all are taken, or when the
  // samples × agents the run may hold would take all running runs past
  // limits::max_held_sample_agents), stores the
  // "running" document (request: setup.description, plus `extra`) and starts
  // body. `setup` must have been through apply_limits.
  started_run start(run_kind kind, const simulation_setup& setup, const json& extra, body_fn body,
                    finished_fn finished = {});

 private:
  static long held_sample_agents(const simulation_setup& setup);

  store& db_;
  const limits& bounds_;
  admission& slots_;
  simulation_jobs& jobs_;
};

}  // namespace formation::api
