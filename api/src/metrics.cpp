#include "formation/api/metrics.hpp"

#include <sstream>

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
      << gauges_.simulations_running() << '\n';
  out << "# HELP formation_sample_agents_held Samples x agents the running simulations may "
         "hold.\n"
         "# TYPE formation_sample_agents_held gauge\n"
         "formation_sample_agents_held "
      << gauges_.sample_agents_held() << "\n";
  out << "# HELP formation_live_runs_running Simulations run live by streams now.\n"
         "# TYPE formation_live_runs_running gauge\n"
         "formation_live_runs_running "
      << gauges_.live_runs_running() << '\n';
  out << "# HELP formation_websocket_streams_open WebSocket streams open now.\n"
         "# TYPE formation_websocket_streams_open gauge\n"
         "formation_websocket_streams_open "
      << gauges_.streams_open() << '\n';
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

}  // namespace formation::api
