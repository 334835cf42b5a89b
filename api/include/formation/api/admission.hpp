#pragma once
// What may run at once: POSTed simulations, live runs of streams, the
// sample-agents their runs may hold, and open WebSocket streams. Each try_
// takes a slot or says no; /metrics reports the counts as gauges.
// Thread-safe.
#include <atomic>

namespace formation::api {

// A simulation POSTed (counted against limits::max_concurrent_simulations)
// or run live by a stream (against limits::max_live_runs).
enum class run_kind { posted, live };

class admission {
 public:
  // A slot for a simulation, or false when max are already running.
  bool try_start_simulation(int max);
  void finish_simulation() { --simulations_; }
  [[nodiscard]] int simulations_running() const noexcept { return simulations_.load(); }
  // The same for the live runs of streams.
  bool try_start_live_run(int max);
  void finish_live_run() { --live_runs_; }
  [[nodiscard]] int live_runs_running() const noexcept { return live_runs_.load(); }

  // Sample-agents (samples × agents) that running simulations may hold,
  // reserved up front: false when count more would pass max.
  bool try_hold_sample_agents(long count, long max);
  void release_sample_agents(long count) { held_sample_agents_ -= count; }
  [[nodiscard]] long sample_agents_held() const noexcept { return held_sample_agents_.load(); }

  // A WebSocket stream, or false when max are already open.
  bool try_open_stream(int max);
  void stream_closed() { --streams_; }
  [[nodiscard]] int streams_open() const noexcept { return streams_.load(); }

 private:
  std::atomic<int> simulations_{0};
  std::atomic<int> live_runs_{0};
  std::atomic<long> held_sample_agents_{0};
  std::atomic<int> streams_{0};
};

// Holds a simulation slot for its lifetime, and the sample-agents its run
// may hold: a 503 with Retry-After when `max` of that kind already run, or
// when `sample_agents` more would pass `max_held` over all runs.
class simulation_slot {
 public:
  simulation_slot(admission& a, int max, run_kind kind = run_kind::posted, long sample_agents = 0,
                  long max_held = 0);
  ~simulation_slot();
  simulation_slot(const simulation_slot&) = delete;
  simulation_slot& operator=(const simulation_slot&) = delete;

 private:
  admission& admission_;
  run_kind kind_;
  long sample_agents_ = 0;
};

}  // namespace formation::api
