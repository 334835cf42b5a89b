// POST /api/v1/formations and GET /api/v1/formations/{id}.
#include "formation/api/formation_json.hpp"
#include "responses.hpp"
#include "routes.hpp"

namespace formation::api::detail {

void add_formation_routes(router& r, store& db, const limits& bounds) {
  r.add("POST", "/api/v1/formations", [&db, &bounds](const request& req, const path_params&) {
    const json spec = parse_object(req.body, bounds.max_json_depth);
    const json doc = formation_document(spec, formation_from_spec(spec, bounds));
    return created("/api/v1/formations", db.create("formations", doc), doc);
  });
  r.add("GET", "/api/v1/formations/{id}", [&db](const request&, const path_params& p) {
    return stored_document(db, "formations", p.at("id"));
  });
}

}  // namespace formation::api::detail
