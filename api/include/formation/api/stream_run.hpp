#pragma once
// What a stream streams, without the socket: a live run of a
// simulation request, whose desired formation can be switched while it runs,
// or the replay of a stored run. Each sample the pacer lets through is handed
// to `emit` with the formation it was tracking; the caller turns it into
// frames. Both run on the caller's thread until the end, a stop or a
// cancellation.
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "formation/api/compute_budget.hpp"
#include "formation/api/json_codec.hpp"
#include "formation/api/simulation_json.hpp"
#include "formation/api/stream_pacer.hpp"
#include "formation/core/formation.hpp"
#include "formation/core/simulation.hpp"

namespace formation::api::stream {

// `segment` counts the formations tracked: 0 until the first retarget, then
// 1, 2, … (a stored run's "segments" in the same order).
using emit_fn = std::function<void(const core::simulation_sample&,
                                   const core::desired_formation& goal, int segment)>;

class live_run {
 public:
  live_run(simulation_setup setup, pacer& clock);

  // Any thread: the segment being run ends at its next sample, and the run
  // continues from the state reached, tracking `next` (same n, checked by
  // the caller) until the original end time. `spec` is what is recorded.
  void retarget(core::desired_formation next, json spec);

  struct outcome {
    // every sample of every segment (a segment's first sample, which repeats
    // the previous one's last state, is left out), and the last summary
    core::simulation_result result;
    json segments = json::array();  // [{"start_time", "formation", "summary"}]
  };
  // `keep_going` is asked at every sample and progress report (cancellation
  // from outside the stream, e.g. DELETE or shutdown). `stop` goes to the
  // core's options (it throws core::interrupted); the time spent waiting on
  // the pacer is excluded from `budget` (when given), which then counts
  // computing time only. The integrator's step limit holds for the whole run,
  // over every segment.
  // `sink` is given the samples of `outcome::result` as they are taken.
  outcome run(const emit_fn& emit, const std::function<bool(double progress)>& keep_going,
              compute_budget* budget = nullptr, const core::interrupt& stop = {},
              const std::function<void(const core::simulation_sample&)>& sink = {});

  [[nodiscard]] const simulation_setup& setup() const noexcept { return setup_; }

 private:
  simulation_setup setup_;
  pacer& clock_;
  std::mutex mutex_;
  std::optional<std::pair<core::desired_formation, json>> pending_;
};

// A stored run: its document, and where its trajectory is (read a chunk at
// a time, trajectory_store.hpp).
struct stored_run {
  std::string id;
  json document;
  store* db = nullptr;
};
// nullopt unless the run is stored and has a trajectory.
[[nodiscard]] std::optional<stored_run> load_stored_run(store& db, const std::string& id);

// Streams the stored samples on the pacer's clock; false when stopped early.
bool replay(const stored_run& run, const limits& bounds, pacer& clock, const emit_fn& emit);

// The formation a stored run was tracking at time t (its request's, or the
// retarget in force then; at a switch time, the one that ended there).
class formation_schedule {
 public:
  formation_schedule(const json& document, const limits& bounds);
  [[nodiscard]] const core::desired_formation& at(double t) const;
  // Which one that is: 0 for the request's, k for the k-th retarget's.
  [[nodiscard]] int segment_at(double t) const;

 private:
  struct in_force {
    double start;
    int segment;
    core::desired_formation formation;
  };
  [[nodiscard]] const in_force& entry_at(double t) const;

  std::vector<in_force> by_start_;  // by start time
};

}  // namespace formation::api::stream
