// POST /api/v1/simulations, GET and DELETE …/{id}, GET …/{id}/trajectory.
// A run is computed on a thread of its own (simulation_runner.hpp): the POST
// waits for it up to the sync budget (201 with the result) and otherwise
// answers 202 while it goes on.
#include <algorithm>
#include <chrono>
#include <thread>

#include "formation/api/plot_svg.hpp"
#include "formation/api/simulation_json.hpp"
#include "formation/api/simulation_runner.hpp"
#include "formation/api/stream_run.hpp"
#include "formation/api/trajectory_store.hpp"
#include "responses.hpp"
#include "routes.hpp"

namespace formation::api::detail {
namespace {

using clock = std::chrono::steady_clock;

// The run: simulate under the runner's budget. DELETE sets job.cancel: the
// callbacks then stop the run at its next sample, keeping what was computed.
simulation_runner::output simulate_posted(const simulation_setup& setup,
                                          simulation_runner::context& ctx) {
  core::simulation_options options = setup.options;
  options.stop = ctx.stop;
  options.sample_sink = ctx.sink;
  const double duration = options.duration;
  simulation_jobs::job& job = ctx.job;
  simulation_runner::output out;
  out.result = core::simulate(
      setup.dynamics, setup.initial, options,
      [&](const core::simulation_sample& s) {
        ctx.started();
        job.progress = (s.t - options.start_time) / duration;
        return !job.cancel;
      },
      [&](double t, long) {
        job.progress = (t - options.start_time) / duration;
        return !job.cancel;
      });
  return out;
}

// Waits up to the sync budget for the run, in slices, so that a client that
// disconnects meanwhile cancels it (req.abandoned).
bool wait_for_run(const simulation_jobs::job& job, const limits& bounds, const request& req) {
  const auto until = clock::now() + std::chrono::milliseconds(bounds.sync_budget_ms);
  constexpr auto slice = std::chrono::milliseconds(20);
  while (true) {
    const auto now = clock::now();
    const auto wait = std::min<clock::duration>(slice, std::max<clock::duration>(until - now, {}));
    if (job.finished.wait_for(wait) == std::future_status::ready) return true;
    if (req.abandoned && req.abandoned->load()) return false;
    if (clock::now() >= until) return false;
  }
}

response start_simulation(store& db, const limits& bounds, admission& slots, simulation_jobs& jobs,
                          const request& req) {
  const compute_budget budget(bounds, req.abandoned);
  const json body = parse_object(req.body, bounds.max_json_depth);
  simulation_runner runner(db, bounds, slots, jobs);
  runner.admit(body, budget);
  // Everything is checked before anything is stored: bad input is a 422 now.
  auto setup = std::make_shared<simulation_setup>(
      budget.run([&] { return simulation_from_request(body, db, bounds, budget.interrupt()); }));
  runner.apply_limits(*setup);
  const simulation_runner::started_run run = runner.start(
      run_kind::posted, *setup, json::object(),
      [setup](simulation_runner::context& ctx) { return simulate_posted(*setup, ctx); });
  if (wait_for_run(*run.job, bounds, req)) {
    return created("/api/v1/simulations", run.id, run.job->document);
  }
  if (req.abandoned && req.abandoned->load()) {
    run.job->request_cancel();  // nobody will come back for it
    run.job->finished.wait();
    return problem_response(api_error(499, "client-disconnected", "Client disconnected",
                                      "the client disconnected: the simulation was cancelled"));
  }
  db.sync();  // a 202 promises the running document, as a 201 the finished one
  response out = json_response(
      202, {{"id", run.id}, {"status", "running"}, {"progress", run.job->progress.load()}});
  out.headers.emplace_back("Location", "/api/v1/simulations/" + run.id);
  return out;
}

// A run computed here shows its job's progress; one computed by another
// server sharing the database, the progress its lease last stored.
json current(store& db, simulation_jobs& jobs, const std::string& id) {
  json doc = load(db, "simulations", id);
  if (doc.value("status", std::string()) != "running") return doc;
  if (const auto job = jobs.find(id)) {
    doc["progress"] = job->progress.load();
  } else if (const auto lease = db.lease_of(id)) {
    doc["progress"] = lease->progress;
  }
  return doc;
}

// A run that another server computes: its lease is marked, that server's
// lease_keeper stops the run within a period, and the run's final document
// is awaited (polled) here. A lease that expires meanwhile, or none, means
// that no server computes it any longer: it is stored "interrupted".
response cancel_elsewhere(store& db, const simulation_jobs& jobs, const std::string& id) {
  const double lease = jobs.ownership().seconds;
  const auto until = clock::now() + std::chrono::duration<double>(2.0 * lease + 1.0);
  db.request_cancel(id);
  for (;;) {
    json doc = load(db, "simulations", id);
    if (doc.value("status", std::string()) != "running") {
      return json_response(200, doc);
    }
    const std::optional<store::lease_state> holder = db.lease_of(id);
    if (!holder || holder->expired) {
      db.interrupt_abandoned_runs("simulations", std::string(interrupted_run_detail), "");
      continue;
    }
    if (clock::now() >= until) {
      throw api_error(409, "running-elsewhere", "Conflict",
                      "simulation " + id + " runs on server " + holder->owner +
                          ", which was asked to cancel it and has not yet; try again");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

}  // namespace

void add_simulation_routes(router& r, store& db, const limits& bounds, admission& slots,
                           simulation_jobs& jobs) {
  r.add("POST", "/api/v1/simulations",
        [&db, &bounds, &slots, &jobs](const request& req, const path_params&) {
          return start_simulation(db, bounds, slots, jobs, req);
        });
  r.add("GET", "/api/v1/simulations/{id}", [&db, &jobs](const request&, const path_params& p) {
    return json_response(200, current(db, jobs, p.at("id")));
  });
  // A running simulation is cancelled, wherever it runs (200 with its final
  // state, status "cancelled"); a finished one is deleted (204).
  r.add("DELETE", "/api/v1/simulations/{id}", [&db, &jobs](const request&, const path_params& p) {
    const std::string& id = p.at("id");
    const json stored = load(db, "simulations", id);  // 404 for an unknown id
    if (const auto job = jobs.find(id)) {
      job->request_cancel();
      job->finished.wait();
      return json_response(200, job->document);
    }
    if (stored.value("status", std::string()) == "running") {
      return cancel_elsewhere(db, jobs, id);
    }
    db.remove("simulations", id);
    response out;
    out.status = 204;
    out.content_type.clear();
    return out;
  });
  r.add("GET", "/api/v1/simulations/{id}/trajectory",
        [&db](const request& req, const path_params& p) {
          const std::string& id = p.at("id");
          const json doc = load(db, "simulations", id);  // 404 for an unknown id
          if (doc.value("status", std::string()) == "running" || !db.trajectory_chunk_at(id, 0)) {
            throw api_error(409, "not-ready", "Not Ready",
                            "the simulation is " + doc.value("status", std::string("unreadable")) +
                                " and has no trajectory yet");
          }
          const auto format = query_parameter(split(req.target).query, "format").value_or("json");
          response out;
          if (format == "csv") {
            out.content_type = "text/csv";
            out.body_pieces = trajectory_csv_pieces(db, id);
          } else if (format == "json") {
            out.body_pieces = trajectory_json_pieces(db, id);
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
