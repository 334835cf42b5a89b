// POST /api/v1/simulations, GET and DELETE …/{id}, GET …/{id}/trajectory.
// A run is computed on a thread of its own: the POST waits for it up to the
// budget (201 with the result) and otherwise answers 202 while it goes on.
#include <chrono>

#include "formation/api/plot_svg.hpp"
#include "formation/api/simulation_json.hpp"
#include "formation/api/stream_run.hpp"
#include "responses.hpp"
#include "routes.hpp"

namespace formation::api::detail {
namespace {

using clock = std::chrono::steady_clock;

// The job: simulate, then store the summary and trajectory (the trajectory
// first, so a completed status always has one).
// The concurrency slot is given back before the final state is stored, so
// that a client who sees the run finished also sees the slot free.
void compute(store& db, const std::string& id, simulation_setup& setup, json request,
             std::shared_ptr<simulation_slot> slot, simulation_jobs::job& job) {
  try {
    const auto begin = clock::now();
    const double duration = setup.options.duration;
    const core::simulation_result result = core::simulate(
        setup.dynamics, setup.initial, setup.options,
        [&](const core::simulation_sample& s) {
          job.progress = s.t / duration;
          return !job.cancel;
        },
        [&](double t, long) {
          job.progress = t / duration;
          return !job.cancel;
        });
    json summary = summary_json(result.summary);
    summary["wall_time_ms"] =
        std::chrono::duration<double, std::milli>(clock::now() - begin).count();
    slot.reset();
    store_finished_run(db, id, result, std::move(summary), std::move(request), duration);
  } catch (const std::exception& e) {
    slot.reset();
    db.replace("simulations", id,
               {{"status", "failed"}, {"detail", e.what()}, {"request", std::move(request)}});
  }
}

response start_simulation(store& db, const limits& bounds, metrics& stats, simulation_jobs& jobs,
                          const request& req) {
  const json body = parse_object(req.body, bounds.max_json_depth);
  // Everything is checked before anything is stored: bad input is a 422 now.
  auto setup = std::make_shared<simulation_setup>(simulation_from_request(body, db, bounds));
  auto slot = std::make_shared<simulation_slot>(stats, bounds.max_concurrent_simulations);
  const json request = setup->description;
  const std::string id =
      db.create("simulations", {{"status", "running"}, {"progress", 0.0}, {"request", request}});
  const auto job = jobs.start(id, [&db, id, setup, slot, request](simulation_jobs::job& j) mutable {
    compute(db, id, *setup, request, std::move(slot), j);
  });
  if (job->finished.wait_for(std::chrono::milliseconds(bounds.sync_budget_ms)) ==
      std::future_status::ready) {
    return created("/api/v1/simulations", id, load(db, "simulations", id));
  }
  response out =
      json_response(202, {{"id", id}, {"status", "running"}, {"progress", job->progress.load()}});
  out.headers.emplace_back("Location", "/api/v1/simulations/" + id);
  return out;
}

json current(store& db, simulation_jobs& jobs, const std::string& id) {
  json doc = load(db, "simulations", id);
  if (const auto job = jobs.find(id); job && doc.at("status") == "running") {
    doc["progress"] = job->progress.load();
  }
  return doc;
}

}  // namespace

void add_simulation_routes(router& r, store& db, const limits& bounds, metrics& stats,
                           simulation_jobs& jobs) {
  r.add("POST", "/api/v1/simulations",
        [&db, &bounds, &stats, &jobs](const request& req, const path_params&) {
          return start_simulation(db, bounds, stats, jobs, req);
        });
  r.add("GET", "/api/v1/simulations/{id}", [&db, &jobs](const request&, const path_params& p) {
    return json_response(200, current(db, jobs, p.at("id")));
  });
  // A running simulation is cancelled (200 with its final state, status
  // "cancelled"); a finished one is deleted (204).
  r.add("DELETE", "/api/v1/simulations/{id}", [&db, &jobs](const request&, const path_params& p) {
    const std::string& id = p.at("id");
    (void)load(db, "simulations", id);  // 404 for an unknown id
    if (const auto job = jobs.find(id)) {
      job->request_cancel();
      job->finished.wait();
      return json_response(200, load(db, "simulations", id));
    }
    db.remove("simulations", id);
    response out;
    out.status = 204;
    out.content_type.clear();
    return out;
  });
  r.add("GET", "/api/v1/simulations/{id}/trajectory",
        [&db](const request& req, const path_params& p) {
          const json doc = load(db, "simulations", p.at("id"));  // 404 for an unknown id
          const std::optional<std::string> stored = db.get_blob(p.at("id"));
          if (!stored) {
            throw api_error(409, "not-ready", "Not Ready",
                            "the simulation is " + doc.at("status").get<std::string>() +
                                " and has no trajectory yet");
          }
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
  r.add("GET", "/api/v1/simulations/{id}/plot.svg",
        [&db, &bounds](const request&, const path_params& p) {
          // The document and trajectory are read once; the document again only
          // to tell an unknown id (404) from a run still without one (409).
          const std::optional<stream::stored_run> run = stream::load_stored_run(db, p.at("id"));
          if (!run) {
            const json doc = load(db, "simulations", p.at("id"));
            throw api_error(409, "not-ready", "Not Ready",
                            "the simulation is " + doc.at("status").get<std::string>() +
                                " and has no trajectory yet");
          }
          response out;
          out.content_type = "image/svg+xml";
          out.body = svg_of(plot_of(*run, bounds));
          return out;
        });
}

}  // namespace formation::api::detail
