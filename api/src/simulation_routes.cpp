// POST /api/v1/simulations, GET …/{id} and GET …/{id}/trajectory.
#include <chrono>

#include "formation/api/simulation_json.hpp"
#include "responses.hpp"
#include "routes.hpp"

namespace formation::api::detail {
namespace {

response run_simulation(store& db, const limits& bounds, metrics& stats, const request& req) {
  const json body = parse_object(req.body);
  simulation_setup setup = simulation_from_request(body, db, bounds);
  const simulation_slot slot(stats, bounds.max_concurrent_simulations);
  const auto begin = std::chrono::steady_clock::now();
  const core::simulation_result result =
      core::simulate(setup.dynamics, setup.initial, setup.options);
  const double wall_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin).count();
  json summary = summary_json(result.summary);
  summary["wall_time_ms"] = wall_ms;
  json doc = {{"status", stop_name(result.summary.stop)},
              {"progress", 1.0},
              {"summary", std::move(summary)},
              {"samples", result.samples.size()},
              {"request", std::move(setup.description)}};
  const std::string id = db.create("simulations", doc);
  db.put_blob(id, trajectory_json(result).dump());
  return created("/api/v1/simulations", id, std::move(doc));
}

}  // namespace

void add_simulation_routes(router& r, store& db, const limits& bounds, metrics& stats) {
  r.add("POST", "/api/v1/simulations",
        [&db, &bounds, &stats](const request& req, const path_params&) {
          return run_simulation(db, bounds, stats, req);
        });
  r.add("GET", "/api/v1/simulations/{id}", [&db](const request&, const path_params& p) {
    return json_response(200, load(db, "simulations", p.at("id")));
  });
  r.add("GET", "/api/v1/simulations/{id}/trajectory",
        [&db](const request& req, const path_params& p) {
          (void)load(db, "simulations", p.at("id"));  // 404 for an unknown id
          const std::optional<std::string> stored = db.get_blob(p.at("id"));
          if (!stored) throw not_found("the simulation has no trajectory yet");
          const auto format = query_parameter(split(req.target).query, "format").value_or("json");
          response out;
          if (format == "csv") {
            out.content_type = "text/csv";
            out.body = trajectory_csv(json::parse(*stored));
          } else if (format == "json") {
            out.body = *stored;
          } else {
            throw bad_request("format must be json or csv");
          }
          return out;
        });
}

}  // namespace formation::api::detail
