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

void metrics::set_replica(const std::string& name) { replica_ = name; }

std::string metrics::labels(const std::string& inner) const {
  if (replica_.empty()) return inner.empty() ? "" : "{" + inner + "}";
  return "{replica=\"" + replica_ + "\"" + (inner.empty() ? "" : "," + inner) + "}";
}

std::string metrics::prometheus_text() const {
  std::ostringstream out;
  const std::lock_guard lock(mutex_);
  out << "# HELP formation_http_requests_total HTTP requests answered, by route and status.\n"
         "# TYPE formation_http_requests_total counter\n";
  for (const auto& [key, count] : requests_) {
    out << "formation_http_requests_total"
        << labels("route=\"" + key.first + "\",status=\"" + std::to_string(key.second) + "\"")
        << ' ' << count << '\n';
  }
  out << "# HELP formation_http_request_duration_seconds Time from a request read to its "
         "response ready.\n"
         "# TYPE formation_http_request_duration_seconds histogram\n";
  for (const auto& [route, h] : latency_) {
    const std::string of_route = "route=\"" + route + "\"";
    long cumulative = 0;
    for (std::size_t b = 0; b < bucket_bounds.size(); ++b) {
      cumulative += h.counts[b];
      std::ostringstream bound;
      bound << bucket_bounds[b];
      out << "formation_http_request_duration_seconds_bucket"
          << labels(of_route + ",le=\"" + bound.str() + "\"") << ' ' << cumulative << '\n';
    }
    out << "formation_http_request_duration_seconds_bucket" << labels(of_route + ",le=\"+Inf\"")
        << ' ' << h.count << '\n';
    out << "formation_http_request_duration_seconds_sum" << labels(of_route) << ' ' << h.sum
        << '\n';
    out << "formation_http_request_duration_seconds_count" << labels(of_route) << ' ' << h.count
        << '\n';
  }
  const auto gauge = [&](const char* name, const char* help, const char* type, auto value) {
    out << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n'
        << name << labels("") << ' ' << value << '\n';
  };
  gauge("formation_simulations_running", "POSTed simulations being computed now.", "gauge",
        gauges_.simulations_running());
  gauge("formation_sample_agents_held", "Samples x agents the running simulations may hold.",
        "gauge", gauges_.sample_agents_held());
  gauge("formation_live_runs_running", "Simulations run live by streams now.", "gauge",
        gauges_.live_runs_running());
  gauge("formation_websocket_streams_open", "WebSocket streams open now.", "gauge",
        gauges_.streams_open());
  gauge("formation_stream_producers_running", "Live runs and replays producing frames.", "gauge",
        producers_.load());
  gauge("formation_stream_frames_sent_total", "Stream frames written to clients.", "counter",
        frames_sent_.load());
  gauge("formation_stream_frames_dropped_total", "Stream frames dropped for slow readers.",
        "counter", frames_dropped_.load());
  return out.str();
}

}  // namespace formation::api
