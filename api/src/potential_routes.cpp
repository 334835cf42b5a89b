// POST /api/v1/potential: the matrix of potential at one configuration
// (docs/mathematics.md §4) in both domains.
#include "formation/api/simulation_json.hpp"
#include "formation/core/potential.hpp"
#include "responses.hpp"
#include "routes.hpp"

namespace formation::api::detail {

void add_potential_routes(router& r, store& db, const limits& bounds) {
  r.add("POST", "/api/v1/potential", [&db, &bounds](const request& req, const path_params&) {
    const json body = parse_object(req.body, bounds.max_json_depth);
    allow_only(body, {"transform", "transform_id", "positions", "avoidance"});
    const resolved_transform t = resolve_transform(body, db, bounds);
    const auto positions = field<core::cvector>(body, "positions");
    if (positions.size() != t.transform.size()) {
      throw invalid_field("/positions", "expected " + std::to_string(t.transform.size()) +
                                            " positions, got " + std::to_string(positions.size()));
    }
    const core::avoidance_radii radii =
        avoidance_from_json(field<json>(body, "avoidance"), "/avoidance");
    const core::potential_report in_z = core::potential_matrix(positions, radii);
    const core::transformed_potential in_xi = core::transform_potential(t.transform, in_z);
    json collisions = json::array();
    for (const core::colliding_pair& c : in_z.collisions) {
      collisions.push_back({{"i", c.i}, {"j", c.j}, {"distance", c.distance}});
    }
    return json_response(200, {{"p_z", core::cmatrix(in_z.p_z.cast<core::complex>())},
                               {"p_xi", in_xi.p_xi},
                               {"input_z", in_z.input},
                               {"input_xi", in_xi.input},
                               {"min_distance", in_z.min_distance},
                               {"collisions", std::move(collisions)}});
  });
}

}  // namespace formation::api::detail
