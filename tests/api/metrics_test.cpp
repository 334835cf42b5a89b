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
