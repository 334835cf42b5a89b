#include "api_documents.hpp"
#include "formation/api/problem.hpp"
#include "responses.hpp"
#include "routes.hpp"

namespace formation::api::detail {
namespace {

// Liveness: a constant, answered on the socket thread, so nothing is built.
response healthz(const request&, const path_params&) {
  response out;
  out.body = R"({"status":"ok"})";
  return out;
}

// Ready when the transport gives no reason not to be (a full compute queue,
// a stop in progress) and the store takes a write.
response readyz(const route_context& c) {
  std::vector<std::string> reasons = *c.readiness ? (*c.readiness)() : std::vector<std::string>{};
  if (const std::optional<std::string> failure = c.db.probe_write()) {
    reasons.push_back("the store does not take writes: " + *failure);
  }
  if (reasons.empty()) return json_response(200, {{"status", "ready"}});
  std::string detail;
  for (const std::string& r : reasons) detail += (detail.empty() ? "" : "; ") + r;
  api_error not_ready(503, "not-ready", "Service Unavailable", detail);
  not_ready.headers.emplace_back("Retry-After", "1");
  return problem_response(not_ready);
}

response openapi(const request&, const path_params&) {
  response out;
  out.body = openapi_document();
  return out;
}

response asyncapi(const request&, const path_params&) {
  response out;
  out.body = asyncapi_document();
  return out;
}

response prometheus_metrics(const metrics& stats) {
  response out;
  out.content_type = "text/plain; version=0.0.4";
  out.body = stats.prometheus_text();
  return out;
}

}  // namespace

void build_route_table(router& r, const route_context& c) {
  r.add("GET", "/healthz", healthz, route_cost::instant);
  r.add("GET", "/readyz", [c](const request&, const path_params&) { return readyz(c); });
  r.add("GET", "/api/v1/openapi.json", openapi, route_cost::instant);
  r.add("GET", "/api/v1/asyncapi.json", asyncapi, route_cost::instant);
  r.add(
      "GET", "/metrics",
      [&stats = c.stats](const request&, const path_params&) { return prometheus_metrics(stats); },
      route_cost::instant);
  add_transform_routes(r, c.db, c.bounds);
  add_stabilizer_routes(r, c.db, c.bounds);
  add_formation_routes(r, c.db, c.bounds);
  add_simulation_routes(r, c.db, c.bounds, c.slots, c.jobs);
  add_potential_routes(r, c.db, c.bounds);
  add_stream_routes(r, c.bounds);
  add_sweep_routes(r, c);
}

}  // namespace formation::api::detail
