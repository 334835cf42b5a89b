#pragma once
// Counters for GET /metrics in the Prometheus text format: requests by route
// and status, a latency histogram by route, simulations and streams running.
// The transport observes each request; thread-safe.
#include <array>
#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <utility>

namespace formation::api {

// A simulation POSTed (counted against limits::max_concurrent_simulations)
// or run live by a stream (against limits::max_live_runs).
enum class run_kind { posted, live };

class metrics {
 public:
  // route: the router's pattern ("" for none: reported as "unmatched").
  void observe(const std::string& route, int status, double seconds);

  // A slot for a simulation, or false when max are already running.
  bool try_start_simulation(int max);
  void finish_simulation();
  [[nodiscard]] int simulations_running() const noexcept { return simulations_.load(); }
  // The same for the live runs of streams.
  bool try_start_live_run(int max);
  void finish_live_run();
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
  // The threads producing streams' frames (live runs and replays).
  void producer_started() { ++producers_; }
  void producer_finished() { --producers_; }
  void frame_sent() { ++frames_sent_; }
  void frame_dropped() { ++frames_dropped_; }

  [[nodiscard]] std::string prometheus_text() const;

  static constexpr std::array<double, 14> bucket_bounds = {
      0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0};

 private:
  struct histogram {
    std::array<long, bucket_bounds.size()> counts{};  // per bucket, not cumulative
    double sum = 0.0;
    long count = 0;
  };
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, int>, long> requests_;
  std::map<std::string, histogram> latency_;
  std::atomic<int> simulations_{0};
  std::atomic<int> live_runs_{0};
  std::atomic<long> held_sample_agents_{0};
  std::atomic<int> streams_{0};
  std::atomic<int> producers_{0};
  std::atomic<long> frames_sent_{0};
  std::atomic<long> frames_dropped_{0};
};

// Holds a simulation slot for its lifetime, and the sample-agents its run
// may hold: a 503 with Retry-After when `max` of that kind already run, or
// when `sample_agents` more would pass `max_held` over all runs.
class simulation_slot {
 public:
  simulation_slot(metrics& m, int max, run_kind kind = run_kind::posted, long sample_agents = 0,
                  long max_held = 0);
  ~simulation_slot();
  simulation_slot(const simulation_slot&) = delete;
  simulation_slot& operator=(const simulation_slot&) = delete;

 private:
  metrics& metrics_;
  run_kind kind_;
  long sample_agents_ = 0;
};

}  // namespace formation::api
