// GET /metrics: Prometheus text with the counters the transport feeds and
// the admission gauges, and the limit on concurrent simulations (503 with
// Retry-After).
#include "formation/api/metrics.hpp"

#include <gtest/gtest.h>

#include "api/api_test_support.hpp"
#include "formation/api/problem.hpp"

namespace {

using namespace formation;
using formation::test::api_client;

TEST(Metrics, CountsRequestsAndBucketsLatencies) {
  api::admission slots;
  api::metrics m(slots);
  m.observe("/healthz", 200, 0.0002);
  m.observe("/healthz", 200, 0.003);
  m.observe("", 404, 0.001);
  const std::string text = m.prometheus_text();
  EXPECT_NE(text.find("formation_http_requests_total{route=\"/healthz\",status=\"200\"} 2"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("formation_http_requests_total{route=\"unmatched\",status=\"404\"} 1"),
            std::string::npos);
  // cumulative buckets: 1 at le=0.0005, 1 at le=0.0025, 2 at le=0.005
  EXPECT_NE(text.find("route=\"/healthz\",le=\"0.0005\"} 1\n"), std::string::npos);
  EXPECT_NE(text.find("route=\"/healthz\",le=\"0.0025\"} 1\n"), std::string::npos);
  EXPECT_NE(text.find("route=\"/healthz\",le=\"0.005\"} 2\n"), std::string::npos);
  EXPECT_NE(text.find("route=\"/healthz\",le=\"+Inf\"} 2\n"), std::string::npos);
  EXPECT_NE(text.find("formation_simulations_running 0"), std::string::npos);
  EXPECT_NE(text.find("formation_websocket_streams_open 0"), std::string::npos);
}

// With a replica name every series carries it, the first of its labels.
TEST(Metrics, EverySeriesNamesTheReplica) {
  api::admission slots;
  api::metrics m(slots);
  m.set_replica("replica-2");
  m.observe("/healthz", 200, 0.0002);
  const std::string text = m.prometheus_text();
  EXPECT_NE(text.find("formation_http_requests_total{replica=\"replica-2\",route=\"/healthz\","
                      "status=\"200\"} 1\n"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("formation_http_request_duration_seconds_bucket{replica=\"replica-2\","
                      "route=\"/healthz\",le=\"+Inf\"} 1\n"),
            std::string::npos);
  EXPECT_NE(text.find("formation_simulations_running{replica=\"replica-2\"} 0\n"),
            std::string::npos);
  std::size_t series = 0;
  std::size_t named = 0;
  std::size_t at = 0;
  while (at < text.size()) {
    const std::size_t end = text.find('\n', at);
    const std::string line = text.substr(at, end - at);
    at = end + 1;
    if (line.empty() || line[0] == '#') continue;
    ++series;
    if (line.find("{replica=\"replica-2\"") != std::string::npos) ++named;
  }
  EXPECT_GT(series, 20u);
  EXPECT_EQ(named, series) << text;
}

TEST(Metrics, SimulationSlotsAreLimitedAndReportedAsGauges) {
  api::admission m;
  const api::metrics stats(m);
  {
    const api::simulation_slot a(m, 2);
    const api::simulation_slot b(m, 2);
    EXPECT_EQ(m.simulations_running(), 2);
    EXPECT_NE(stats.prometheus_text().find("formation_simulations_running 2\n"), std::string::npos);
    ASSERT_TRUE(m.try_open_stream(1));
    EXPECT_FALSE(m.try_open_stream(1));
    EXPECT_NE(stats.prometheus_text().find("formation_websocket_streams_open 1\n"),
              std::string::npos);
    m.stream_closed();
    try {
      const api::simulation_slot c(m, 2);
      ADD_FAILURE() << "a third slot was granted";
    } catch (const api::api_error& e) {
      EXPECT_EQ(e.status(), 503);
      ASSERT_FALSE(e.headers.empty());
      EXPECT_EQ(e.headers.front().first, "Retry-After");
    }
  }
  EXPECT_EQ(m.simulations_running(), 0);
}

TEST(Metrics, ServedAsPrometheusText) {
  api_client c;
  c.service.metrics().observe("/healthz", 200, 0.001);
  const api::response r = c.get("/metrics");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.content_type, "text/plain; version=0.0.4");
  EXPECT_NE(r.body.find("# TYPE formation_http_requests_total counter"), std::string::npos);
}

}  // namespace
