#include "formation/api/service.hpp"

#include "formation/api/simulation_runner.hpp"
#include "formation/api/transform_json.hpp"
#include "openapi_document.hpp"
#include "responses.hpp"
#include "routes.hpp"

namespace formation::api {

service::service(store& db, limits bounds) : db_(db), bounds_(bounds) {
  mark_interrupted_runs();
  summarize_transforms();
  for (const std::string& id : detail::upgrade_stored_stabilizers(db_, bounds_)) {
    startup_warnings_.push_back("stabilizer " + id + " cannot be read; it is left as it is");
  }
  router_.add(
      "GET", "/healthz",
      [](const request&, const path_params&) {
        return detail::json_response(200, {{"status", "ok"}});
      },
      route_cost::instant);
  // Readiness: the transport's reasons (a full compute queue, a stop in
  // progress) and whether the store takes a write.
  router_.add("GET", "/readyz", [this](const request&, const path_params&) {
    std::vector<std::string> reasons = readiness_probe_ ? readiness_probe_() : std::vector<std::string>{};
    if (const std::optional<std::string> failure = db_.probe_write()) {
      reasons.push_back("the store does not take writes: " + *failure);
    }
    if (reasons.empty()) return detail::json_response(200, {{"status", "ready"}});
    std::string detail;
    for (const std::string& r : reasons) detail += (detail.empty() ? "" : "; ") + r;
    api_error not_ready(503, "not-ready", "Service Unavailable", detail);
    not_ready.headers.emplace_back("Retry-After", "1");
    response out = problem_response(not_ready);
    return out;
  });
  router_.add(
      "GET", "/api/v1/openapi.json",
      [](const request&, const path_params&) {
        response out;
        out.body = detail::openapi_document();
        return out;
      },
      route_cost::instant);
  router_.add(
      "GET", "/metrics",
      [this](const request&, const path_params&) {
        response out;
        out.content_type = "text/plain; version=0.0.4";
        out.body = metrics_.prometheus_text();
        return out;
      },
      route_cost::instant);
  detail::add_transform_routes(router_, db_, bounds_);
  detail::add_stabilizer_routes(router_, db_, bounds_);
  detail::add_formation_routes(router_, db_, bounds_);
  detail::add_simulation_routes(router_, db_, bounds_, metrics_, jobs_);
  detail::add_potential_routes(router_, db_, bounds_);
}

void service::set_readiness_probe(std::function<std::vector<std::string>()> probe) {
  readiness_probe_ = std::move(probe);
}

void service::serve_files(const std::filesystem::path& root) {
  files_ = static_files(root);  // a bad root throws here, leaving the old one
  router_.set_fallback(
      [this](const request& r, const path_params&) { return files_->serve(r); });
}

// A run that was computing when the server last stopped cannot finish: say so.
void service::mark_interrupted_runs() {
  const store::status_change changed = db_.set_status_where("simulations", "running", "interrupted",
                                                            std::string(interrupted_run_detail));
  for (const std::string& id : changed.unreadable) {
    startup_warnings_.push_back("simulation " + id + " cannot be read; it is left as it is");
  }
}

// Transforms stored before listings had summaries get theirs.
void service::summarize_transforms() {
  for (const std::string& id : db_.fill_summaries("transforms", transform_summary)) {
    startup_warnings_.push_back("transform " + id +
                                " cannot be read; it is left out of listings");
  }
}

}  // namespace formation::api
