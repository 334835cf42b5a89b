// POST /api/v1/sweeps, GET (the list), GET and DELETE …/{id}, GET
// …/{id}/runs (paged JSON, or CSV). A sweep is queued at once (202); the
// sweep workers of every server sharing the database compute its runs
// (sweep_workers.hpp), and GET adds up what they recorded so far.
#include <cmath>
#include <sstream>

#include "formation/api/compute_budget.hpp"
#include "formation/api/simulation_json.hpp"
#include "formation/api/simulation_runner.hpp"
#include "formation/api/sweep_aggregate.hpp"
#include "formation/api/sweep_spec.hpp"
#include "formation/api/sweep_workers.hpp"
#include "responses.hpp"
#include "routes.hpp"

namespace formation::api::detail {
namespace {

constexpr const char* prefix = "/api/v1/sweeps";
constexpr int result_page = 1000;  // results read at a time

// Run `index` of the sweep checked as POST /api/v1/simulations checks a
// body: a problem names the field under /simulation and the run.
void check_run(const sweep_spec& spec, std::int64_t index, const route_context& c,
               const compute_budget& budget) {
  const sweep_spec::run run = spec.make_run(index);
  try {
    const simulation_runner runner(c.db, c.bounds, c.slots, c.jobs);
    runner.admit(run.body, budget);
    simulation_setup setup = budget.run(
        [&] { return simulation_from_request(run.body, c.db, c.bounds, budget.interrupt()); });
    apply_run_limits(setup, c.bounds);
  } catch (...) {
    const api_error e = current_problem();
    std::vector<field_problem> fields;
    for (const field_problem& f : e.fields())
      fields.push_back({"/simulation" + f.pointer, f.detail});
    throw api_error(
        e.status(), e.slug(), e.title(),
        "run " + std::to_string(index) + " (" + run.parameters.dump() + "): " + e.what(),
        std::move(fields));
  }
}

response start_sweep(const route_context& c, const request& req) {
  const compute_budget budget(c.bounds, req.abandoned);
  const json body = parse_object(req.body, c.bounds.max_json_depth);
  const sweep_spec spec = sweep_from_request(body, c.bounds);
  const std::int64_t runs = spec.runs();
  // The first and the last run hold every field's first and last value.
  check_run(spec, 0, c, budget);
  if (runs > 1) check_run(spec, runs - 1, c, budget);
  const json doc = {{"status", "running"}, {"runs", runs}, {"request", spec.request()}};
  const std::string id =
      c.db.create_sweep(doc, {{"runs", runs}, {"kind", spec.count ? "count" : "grid"}}, runs);
  if (c.sweeps != nullptr) c.sweeps->wake();
  response out = json_response(202, {{"id", id}, {"status", "running"}, {"runs", runs}});
  out.headers.emplace_back("Location", std::string(prefix) + "/" + id);
  return out;
}

std::vector<json> all_results(store& db, const std::string& id) {
  std::vector<json> out;
  std::int64_t after = -1;
  for (;;) {
    auto page = db.sweep_results(id, after, result_page);
    for (auto& [index, result] : page) out.push_back(std::move(result));
    if (page.size() < static_cast<std::size_t>(result_page)) return out;
    after = page.back().first;
  }
}

// The stored document with the runs' counts, the status they give
// ("completed" once none is queued or computing) and the progress.
json sweep_progress(store& db, const std::string& id) {
  json doc = load(db, "sweeps", id);
  const store::sweep_counts counts = db.count_sweep_runs(id);
  const auto runs = doc.value("runs", std::int64_t{0});
  if (doc.value("status", std::string()) == "running" && counts.queued + counts.claimed == 0) {
    doc["status"] = "completed";
  }
  doc["counts"] = {{"queued", counts.queued},
                   {"running", counts.claimed},
                   {"done", counts.done},
                   {"cancelled", counts.cancelled}};
  doc["progress"] =
      runs > 0 ? static_cast<double>(counts.done + counts.cancelled) / static_cast<double>(runs)
               : 1.0;
  return doc;
}

// The same with the aggregate of the results recorded so far.
json sweep_view(store& db, const std::string& id) {
  json doc = sweep_progress(db, id);
  doc["aggregate"] = sweep_aggregate(all_results(db, id));
  return doc;
}

std::int64_t after_index(const std::string& query) {
  const std::optional<std::string> text = query_parameter(query, "after");
  if (!text) return -1;
  try {
    std::size_t used = 0;
    const long long after = std::stoll(*text, &used);
    if (used == text->size() && after >= -1) return after;
  } catch (const std::exception&) {
  }
  throw bad_request("after must be a run index, got \"" + *text + "\"");
}

std::string csv_field(const json& value) {
  if (value.is_null()) return "";
  if (value.is_string()) {
    std::string quoted = "\"";
    for (const char ch : value.get<std::string>())
      quoted += ch == '"' ? std::string("\"\"") : std::string(1, ch);
    return quoted + "\"";
  }
  return value.dump();
}

// Every recorded run, one line each: the varied parameters first.
std::string runs_csv(store& db, const std::string& id, const json& doc) {
  std::vector<std::string> parameters;
  const json& request = doc.at("request");
  if (request.contains("grid")) {
    for (const auto& [pointer, values] : request["grid"].items()) parameters.push_back(pointer);
  } else {
    parameters.emplace_back("seed");
  }
  const char* columns[] = {"status",       "converged",    "final_error",
                           "min_distance", "collisions",   "settling_time",
                           "steps",        "wall_time_ms", "detail"};
  std::ostringstream out;
  out << "index";
  for (const std::string& p : parameters) out << ',' << csv_field(json(p));
  for (const char* column : columns) out << ',' << column;
  out << '\n';
  for (const json& r : all_results(db, id)) {
    if (!r.is_object()) continue;
    out << r.value("index", std::int64_t{-1});
    const json& given = r.value("parameters", json::object());
    for (const std::string& p : parameters) out << ',' << csv_field(given.value(p, json(nullptr)));
    for (const char* column : columns) out << ',' << csv_field(r.value(column, json(nullptr)));
    out << '\n';
  }
  return out.str();
}

response runs_page(store& db, const limits& bounds, const std::string& id, const request& req) {
  const json doc = load(db, "sweeps", id);  // 404 for an unknown id
  const std::string query = split(req.target).query;
  const std::string format = query_parameter(query, "format").value_or("json");
  if (format == "csv") {
    response out;
    out.content_type = "text/csv";
    out.body = runs_csv(db, id, doc);
    return out;
  }
  if (format != "json") throw bad_request("format must be json or csv");
  const int limit = page_limit(query, bounds);
  const auto page = db.sweep_results(id, after_index(query), limit);
  json items = json::array();
  for (const auto& [index, result] : page) items.push_back(result);
  json body = {{"items", std::move(items)}};
  if (page.size() == static_cast<std::size_t>(limit)) {
    body["next"] = std::string(prefix) + "/" + id + "/runs?limit=" + std::to_string(limit) +
                   "&after=" + std::to_string(page.back().first);
  }
  return json_response(200, body);
}

}  // namespace

void add_sweep_routes(router& r, const route_context& c) {
  r.add("POST", prefix,
        [c](const request& req, const path_params&) { return start_sweep(c, req); });
  r.add("GET", prefix, [&db = c.db, &bounds = c.bounds](const request& req, const path_params&) {
    return listing(db, "sweeps", prefix, req, bounds);
  });
  r.add("GET", std::string(prefix) + "/{id}", [&db = c.db](const request&, const path_params& p) {
    return json_response(200, sweep_view(db, p.at("id")));
  });
  // A sweep with runs to go is cancelled (200: its queued runs are not
  // computed; those computing stop within an idle period of the workers,
  // sweep_workers::watch); a finished one is deleted (204).
  r.add("DELETE", std::string(prefix) + "/{id}",
        [&db = c.db](const request&, const path_params& p) {
          const std::string& id = p.at("id");
          if (sweep_progress(db, id).at("status") == "running") {
            db.cancel_sweep_runs(id);
            std::optional<json> stored = db.get("sweeps", id);
            if (!stored) throw not_found("no sweep with id \"" + id + "\"");  // deleted meanwhile
            (*stored)["status"] = "cancelled";
            db.replace("sweeps", id, *stored);
            return json_response(200, sweep_view(db, id));
          }
          db.remove("sweeps", id);
          response out;
          out.status = 204;
          out.content_type.clear();
          return out;
        });
  r.add("GET", std::string(prefix) + "/{id}/runs",
        [&db = c.db, &bounds = c.bounds](const request& req, const path_params& p) {
          return runs_page(db, bounds, p.at("id"), req);
        });
}

}  // namespace formation::api::detail
