#include "formation/api/service.hpp"

#include "openapi_document.hpp"
#include "responses.hpp"
#include "routes.hpp"

namespace formation::api {

service::service(store& db, limits bounds) : db_(db), bounds_(bounds) {
  router_.add("GET", "/healthz", [](const request&, const path_params&) {
    return detail::json_response(200, {{"status", "ok"}});
  });
  router_.add("GET", "/api/v1/openapi.json", [](const request&, const path_params&) {
    response out;
    out.body = detail::openapi_document();
    return out;
  });
  router_.add("GET", "/metrics", [this](const request&, const path_params&) {
    response out;
    out.content_type = "text/plain; version=0.0.4";
    out.body = metrics_.prometheus_text();
    return out;
  });
  detail::add_transform_routes(router_, db_, bounds_);
  detail::add_stabilizer_routes(router_, db_, bounds_);
  detail::add_formation_routes(router_, db_, bounds_);
  detail::add_simulation_routes(router_, db_, bounds_, metrics_);
  detail::add_potential_routes(router_, db_, bounds_);
}

}  // namespace formation::api
