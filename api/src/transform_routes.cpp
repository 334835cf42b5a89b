// POST/GET/DELETE /api/v1/transforms and the paginated list.
#include "formation/api/compute_budget.hpp"
#include "formation/api/transform_json.hpp"
#include "formation/core/transform_analysis.hpp"
#include "responses.hpp"
#include "routes.hpp"

namespace formation::api::detail {
namespace {

// The analysis stored with a transform costs O(n³), or O(n⁴) past a
// vanishing leading pivot: refused from the cost model when over budget.
// The pivots are probed (one O(n³) elimination) only when the worst case
// would not fit.
void admit_analysis(const core::transform& t, const compute_budget& budget) {
  const int n = t.size();
  if (budget.affordable(cost::analysis(n, 0))) return;
  const int pivots =
      budget.run([&] { return core::nonzero_leading_pivots(t.inverse(), budget.interrupt()); });
  budget.admit(cost::analysis(n, pivots),
               "the analysis of this transform (n = " + std::to_string(n) +
                   (pivots < n ? ", leading pivot " + std::to_string(pivots + 1) +
                                     " of inverse(Phi) vanishes: one LU per leading block after it)"
                               : ")"));
}

}  // namespace

void add_transform_routes(router& r, store& db, const limits& bounds) {
  const std::string prefix = "/api/v1/transforms";
  r.add("POST", prefix, [&db, &bounds, prefix](const request& req, const path_params&) {
    const compute_budget budget(bounds, req.abandoned);  // reading the request counts too
    const json spec = parse_object(req.body, bounds.max_json_depth);
    const core::transform t = transform_from_spec(spec, bounds);
    admit_analysis(t, budget);
    const json doc = budget.run([&] { return transform_document(spec, t, budget.interrupt()); });
    return created(prefix, db.create("transforms", doc, transform_summary(doc)), doc);
  });
  r.add("GET", prefix + "/{id}", [&db](const request&, const path_params& p) {
    return stored_document(db, "transforms", p.at("id"));
  });
  r.add("DELETE", prefix + "/{id}", [&db](const request&, const path_params& p) {
    if (!db.remove("transforms", p.at("id"))) {
      throw not_found("no transform with id \"" + p.at("id") + "\"");
    }
    response out;
    out.status = 204;
    out.content_type.clear();
    return out;
  });
  // the list is of summaries; GET /transforms/{id} has the matrices
  r.add("GET", prefix, [&db, &bounds, prefix](const request& req, const path_params&) {
    return listing(db, "transforms", prefix, req, bounds);
  });
}

}  // namespace formation::api::detail
