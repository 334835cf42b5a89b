#include "formation/api/metrics.hpp"

#include <sstream>

#include "formation/api/problem.hpp"

namespace formation::api {
namespace {

std::string label(const std::string& route) { return route.empty() ? "unmatched" : route; }

}  // namespace

void metrics::observe(const std::string& route, int status, double seconds) {
  const std::lock_guard lock(mutex_);
  ++requests_[{label(route), status}];
  histogram& h = latency_[label(route)];
  std::size_t bucket = 0;
  while (bucket < bucket_bounds.size() && seconds > bucket_bounds[bucket]) ++bucket;
  if (bucket < bucket_bounds.size()) ++h.counts[bucket];
  h.sum += seconds;
  ++h.count;
}

namespace {

bool try_increment(std::atomic<int>& counter, int max) {
  int running = counter.load();
  while (running < max) {
    if (counter.compare_exchange_weak(running, running + 1)) return true;
  }
  return false;
}

}  // namespace

bool metrics::try_start_simulation(int max) { return try_increment(simulations_, max); }

void metrics::finish_simulation() { --simulations_; }

bool metrics::try_start_live_run(int max) { return try_increment(live_runs_, max); }

void metrics::finish_live_run() { --live_runs_; }

bool metrics::try_open_stream(int max) { return try_increment(streams_, max); }

bool metrics::try_hold_sample_agents(long count, long max) {
  long held = held_sample_agents_.load();
  do {
    if (held + count > max) return false;
  } while (!held_sample_agents_.compare_exchange_weak(held, held + count));
  return true;
}

std::string metrics::prometheus_text() const {
  std::ostringstream out;
  const std::lock_guard lock(mutex_);
  out << "# HELP formation_http_requests_total HTTP requests answered, by route and status.\n"
         "# TYPE formation_http_requests_total counter\n";
  for (const auto& [key, count] : requests_) {
    out << "formation_http_requests_total{route=\"" << key.first << "\",status=\"" << key.second
        << "\"} " << count << '\n';
  }
  out << "# HELP formation_http_request_duration_seconds Time from a request read to its "
         "response ready.\n"
         "# TYPE formation_http_request_duration_seconds histogram\n";
  for (const auto& [route, h] : latency_) {
    long cumulative = 0;
    for (std::size_t b = 0; b < bucket_bounds.size(); ++b) {
      cumulative += h.counts[b];
      out << "formation_http_request_duration_seconds_bucket{route=\"" << route << "\",le=\""
          << bucket_bounds[b] << "\"} " << cumulative << '\n';
    }
    out << "formation_http_request_duration_seconds_bucket{route=\"" << route << "\",le=\"+Inf\"} "
        << h.count << '\n';
    out << "formation_http_request_duration_seconds_sum{route=\"" << route << "\"} " << h.sum
        << '\n';
    out << "formation_http_request_duration_seconds_count{route=\"" << route << "\"} " << h.count
        << '\n';
  }
  out << "# HELP formation_simulations_running POSTed simulations being computed now.\n"
         "# TYPE formation_simulations_running gauge\n"
         "formation_simulations_running "
      << simulations_.load() << '\n';
  out << "# HELP formation_sample_agents_held Samples x agents the running simulations may "
         "hold.\n"
         "# TYPE formation_sample_agents_held gauge\n"
         "formation_sample_agents_held "
      << held_sample_agents_.load() << "\n";
  out << "# HELP formation_live_runs_running Simulations run live by streams now.\n"
         "# TYPE formation_live_runs_running gauge\n"
         "formation_live_runs_running "
      << live_runs_.load() << '\n';
  out << "# HELP formation_websocket_streams_open WebSocket streams open now.\n"
         "# TYPE formation_websocket_streams_open gauge\n"
         "formation_websocket_streams_open "
      << streams_.load() << '\n';
  out << "# HELP formation_stream_producers_running Live runs and replays producing frames.\n"
         "# TYPE formation_stream_producers_running gauge\n"
         "formation_stream_producers_running "
      << producers_.load() << '\n';
  out << "# HELP formation_stream_frames_sent_total Stream frames written to clients.\n"
         "# TYPE formation_stream_frames_sent_total counter\n"
         "formation_stream_frames_sent_total "
      << frames_sent_.load() << '\n';
  out << "# HELP formation_stream_frames_dropped_total Stream frames dropped for slow readers.\n"
         "# TYPE formation_stream_frames_dropped_total counter\n"
         "formation_stream_frames_dropped_total "
      << frames_dropped_.load() << '\n';
  return out.str();
}

simulation_slot::simulation_slot(metrics& m, int max, run_kind kind, long sample_agents,
                                 long max_held)
    : metrics_(m), kind_(kind) {
  const bool live = kind == run_kind::live;
  if (!(live ? m.try_start_live_run(max) : m.try_start_simulation(max))) {
    api_error busy(503, "busy", "Service Unavailable",
                   "the server is running its limit of " + std::to_string(max) +
                       (live ? " live streamed simulations" : " simulations") +
                       " at once; retry shortly");
    busy.headers.emplace_back("Retry-After", "1");
    throw busy;
  }
  if (sample_agents > 0 && !m.try_hold_sample_agents(sample_agents, max_held)) {
    live ? m.finish_live_run() : m.finish_simulation();
    api_error busy(503, "busy", "Service Unavailable",
                   "the simulations running hold " + std::to_string(m.sample_agents_held()) +
                       " sample-agents; this one's " + std::to_string(sample_agents) +
                       " more would pass the limit of " + std::to_string(max_held) +
                       " (--max-held-sample-agents); retry shortly");
    busy.headers.emplace_back("Retry-After", "1");
    throw busy;
  }
  sample_agents_ = sample_agents;
}

simulation_slot::~simulation_slot() {
  if (sample_agents_ > 0) metrics_.release_sample_agents(sample_agents_);
  if (kind_ == run_kind::live) {
    metrics_.finish_live_run();
  } else {
    metrics_.finish_simulation();
  }
}

}  // namespace formation::api
