#pragma once
// Counters for GET /metrics in the Prometheus text format: requests by route
// and status, a latency histogram by route, stream producers and frames, and
// as gauges what `admission` counts (simulations, streams). The transport
// observes each request; thread-safe.
#include <array>
#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <utility>

#include "formation/api/admission.hpp"

namespace formation::api {

class metrics {
 public:
  explicit metrics(const admission& gauges) : gauges_(gauges) {}

  // route: the router's pattern ("" for none: reported as "unmatched").
  void observe(const std::string& route, int status, double seconds);

  // The threads producing streams' frames (live runs and replays).
  void producer_started() { ++producers_; }
  void producer_finished() { --producers_; }
  void frame_sent() { ++frames_sent_; }
  void frame_dropped() { ++frames_dropped_; }

  [[nodiscard]] std::string prometheus_text() const;

  // Every series carries the label replica="name", so that the servers
  // sharing one database tell theirs apart; "" (the default): no such
  // label. The name is the server's --replica-name, checked there.
  void set_replica(const std::string& name);

  static constexpr std::array<double, 14> bucket_bounds = {
      0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0};

 private:
  struct histogram {
    std::array<long, bucket_bounds.size()> counts{};  // per bucket, not cumulative
    double sum = 0.0;
    long count = 0;
  };
  // The series' labels: `inner` ("route=\"/healthz\"", or "") with the
  // replica's, in braces; "" when there are none.
  [[nodiscard]] std::string labels(const std::string& inner) const;

  mutable std::mutex mutex_;
  std::string replica_;  // set before serving, read only after
  std::map<std::pair<std::string, int>, long> requests_;
  std::map<std::string, histogram> latency_;
  const admission& gauges_;
  std::atomic<int> producers_{0};
  std::atomic<long> frames_sent_{0};
  std::atomic<long> frames_dropped_{0};
};

}  // namespace formation::api
