#include "formation/api/simulation_runner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "formation/api/trajectory_store.hpp"
#include "formation/core/error.hpp"
#include "formation/core/stabilizer.hpp"
#include "formation/core/stabilizer_design.hpp"
#include "stabilizer_json.hpp"

namespace formation::api {
namespace {

// A field of a body not yet validated, read only when it is a string: the
// admission estimate looks before the body's checks run, and a field of
// another type is left to them (a 422 naming it).
std::string text_or_empty(const json& object, const char* key) {
  const auto found = object.find(key);
  return found != object.end() && found->is_string() ? found->get<std::string>() : std::string();
}

using clock = std::chrono::steady_clock;

// The finished run's document, committed with the trajectory's last chunk,
// so that a finished status always has its whole trajectory.
// Nothing is stored once the run's lease is lost: another server has stored
// it "interrupted" (lease_keeper.hpp).
json store_result(store& db, const std::string& id, core::stop_reason stop, std::size_t samples,
                  double progress, json summary, const json& request, const json& extra,
                  std::optional<trajectory_writer::last_chunk> last,
                  const simulation_jobs::job& job) {
  json doc = {{"status", std::string(core::to_string(stop))},
              {"progress", progress},
              {"summary", std::move(summary)},
              {"samples", samples},
              {"request", request}};
  doc.update(extra);
  if (job.cause() == simulation_jobs::stop_cause::lease_lost) return doc;
  if (last) {
    db.replace_with_last_chunk("simulations", id, doc, last->index, last->chunk);
  } else {
    db.replace("simulations", id, doc);
  }
  return doc;
}

// The run has ended: its lease goes. A failure leaves the lease to expire;
// the run is then stored "interrupted" if its end was not stored.
void release_lease(store& db, const std::string& id, const std::string& owner) noexcept {
  try {
    db.release_lease(id, owner);
  } catch (const std::exception&) {
    // the lease expires
  }
}

// A run stopped by the agent-steps cap says so beside the core's warning.
void explain_step_limit(const core::simulation_summary& s, long agent_step_cap, int n,
                        const limits& bounds, json& doc) {
  if (s.stop != core::stop_reason::step_limit || agent_step_cap >= bounds.max_steps) return;
  doc["detail"] = "stopped at the limit of " + std::to_string(bounds.max_agent_steps) +
                  " agent-steps per simulation (--max-agent-steps): " + std::to_string(n) +
                  " agents x " + std::to_string(agent_step_cap) +
                  " integrator steps; the result is partial";
}

// The transform a simulation request names, as far as it can be read
// without building it: n, and whether its stabilizer's arithmetic is real.
// Weights do not count: the stabilizer of a weighted transform is found on
// its base (core::stabilize_single), whose matrix is real unless an entry
// of a "matrix" kind has an imaginary part.
struct declared_transform {
  std::optional<int> n;
  bool real = true;
};

// Entries are numbers or [re, im] (json_codec.hpp).
bool imaginary(const json& entry) {
  return entry.is_array() && entry.size() == 2 && entry[1].is_number() &&
         entry[1].get<double>() != 0.0;
}
bool any_imaginary_in_rows(const json& rows) {
  return rows.is_array() && std::any_of(rows.begin(), rows.end(), [](const json& row) {
           return row.is_array() && std::any_of(row.begin(), row.end(), imaginary);
         });
}

declared_transform declared_transform_of(const json& body, store& db) {
  declared_transform out;
  std::optional<json> stored;
  const json* spec = nullptr;
  if (body.contains("transform_id") && body["transform_id"].is_string()) {
    stored = db.get("transforms", body["transform_id"].get<std::string>());
    if (!stored) return out;
    if (stored->contains("n") && (*stored)["n"].is_number_integer()) {
      out.n = (*stored)["n"].get<int>();
    }
    if (stored->contains("spec") && (*stored)["spec"].is_object()) spec = &(*stored)["spec"];
  } else if (body.contains("transform") && body["transform"].is_object()) {
    spec = &body["transform"];
  }
  if (!spec) return out;
  const std::string kind = text_or_empty(*spec, "kind");
  const bool inline_spec = !stored;
  if (inline_spec && kind == "paper_hexagon") out.n = 6;
  if (inline_spec && kind == "jacobi" && spec->contains("n") && (*spec)["n"].is_number_integer()) {
    out.n = (*spec)["n"].get<int>();
  }
  if (kind == "matrix" && spec->contains("matrix") && (*spec)["matrix"].is_array()) {
    if (inline_spec) out.n = static_cast<int>((*spec)["matrix"].size());
    out.real = !any_imaginary_in_rows((*spec)["matrix"]);
  }
  return out;
}

// The stabilizer an inline Jacobi chain gets without the greedy search
// (stabilizer.hpp), with the given or the matched pairing: the unit-step D
// for the order (n−1, 0, 1, …, n−2), the level D (or, matched, the
// unit-step D of the matched pairing) for the paper's order (no "order", or
// 0, 1, …, n−1). Both are O(n³), so their cost is known without the greedy
// search's worst case.
enum class direct_stabilizer { none, unit_step, levels };

direct_stabilizer direct_stabilizer_of(const json& body, int n) {
  if (!body.contains("transform") || !body["transform"].is_object()) return direct_stabilizer::none;
  if (body.contains("pairing") && !body["pairing"].is_string()) return direct_stabilizer::none;
  const json& spec = body["transform"];
  if (text_or_empty(spec, "kind") != "jacobi") return direct_stabilizer::none;
  if (!spec.contains("order")) return direct_stabilizer::levels;
  const json& order = spec["order"];
  if (!order.is_array() || order.size() != static_cast<std::size_t>(n)) {
    return direct_stabilizer::none;
  }
  bool natural = true;
  bool last_agent_first = true;
  for (int k = 0; k < n; ++k) {
    const json& agent = order[static_cast<std::size_t>(k)];
    if (!agent.is_number_integer()) return direct_stabilizer::none;
    natural = natural && agent.get<int>() == k;
    last_agent_first = last_agent_first && agent.get<int>() == (k == 0 ? n - 1 : k - 1);
  }
  if (last_agent_first) return direct_stabilizer::unit_step;
  return natural ? direct_stabilizer::levels : direct_stabilizer::none;
}

// A run the server stopped when it shut down is stored "interrupted" with
// the detail start-up gives the runs an earlier process left running;
// `fields` override the stored document's status (store_result).
void explain_shutdown(const core::simulation_summary& s, const simulation_jobs::job& job,
                      json& fields) {
  if (s.stop != core::stop_reason::callback || !job.stopped_by_server()) return;
  fields["status"] = "interrupted";
  fields["detail"] = std::string(interrupted_run_detail);
}

// samples × agents over limits::max_sample_agents is a 422.
void check_sample_agents(double duration, double sample_interval, long n, const limits& bounds) {
  const double samples = std::ceil(duration / sample_interval) + 1.0;
  const double sample_agents = samples * static_cast<double>(n);
  if (!(sample_agents > static_cast<double>(bounds.max_sample_agents))) return;
  throw invalid_field(
      "/sample_interval",
      "duration / sample_interval gives " + std::to_string(long(samples)) + " samples of " +
          std::to_string(n) + " agents, " + std::to_string(long(sample_agents)) +
          " sample-agents over the limit of " + std::to_string(bounds.max_sample_agents) +
          " per simulation (--max-sample-agents): give a longer "
          "sample_interval or a shorter duration");
}

}  // namespace

void simulation_runner::admit(const json& body, const compute_budget& budget) const {
  if (!body.is_object()) return;
  const declared_transform declared = declared_transform_of(body, db_);
  const std::optional<int> n = declared.n;
  const bool real = declared.real;
  if (!n || *n < 1 || *n > bounds_.max_agents) return;
  const json duration = body.value("duration", json(10.0));
  const json interval = body.value("sample_interval", json(0.1));
  if (duration.is_number() && interval.is_number() && interval.get<double>() > 0.0) {
    check_sample_agents(duration.get<double>(), interval.get<double>(), *n, bounds_);
  }
  if (body.contains("d") || body.contains("stabilizer_id")) return;
  const bool second_order = text_or_empty(body, "dynamics") == "double";
  const direct_stabilizer direct =
      *n > core::unit_step_first_above ? direct_stabilizer_of(body, *n) : direct_stabilizer::none;
  // The level D at its worst: after a failed unit-step D, and for the
  // matched pairing a check of its candidate on the way; up to
  // core::component_search_up_to the component search runs after it, and
  // up to core::level_search_up_to the greedy search when that one finds
  // nothing.
  double first_try = cost::greedy_search(*n, real) + cost::component_search(*n, real);
  if (direct == direct_stabilizer::unit_step) first_try = cost::stabilizer_first_try(*n, real);
  if (direct == direct_stabilizer::levels) {
    first_try = cost::stabilizer_first_try(*n, real) + cost::level_candidate(*n, real) +
                cost::verification(*n, false) +
                (*n <= core::component_search_up_to ? cost::component_search(*n, real) : 0.0) +
                (*n <= core::level_search_up_to ? cost::greedy_search(*n, real) : 0.0);
  }
  // An lq or a transient objective's descent comes after the construction (a
  // simulation's own stabilizer has no quality report). An unknown name is
  // refused later, when the body is read.
  const auto objective = detail::objective_named(text_or_empty(body, "objective"));
  if (objective == core::design_objective::lq || objective == core::design_objective::transient) {
    first_try += cost::design_objective(*n, real, *objective, body.contains("rate"));
  }
  budget.admit(first_try + (second_order ? cost::verification(*n, true) : 0.0),
               "computing this simulation's stabilizer at n = " + std::to_string(*n) +
                   (real ? "" : " in complex arithmetic") +
                   (direct != direct_stabilizer::none
                        ? std::string(" (the unit-step or the level D)")
                        : " (at worst the greedy search; compute it with POST "
                          "/api/v1/stabilizers, whose search is budgeted, and give its "
                          "stabilizer_id)"));
}

simulation_runner::simulation_runner(store& db, const limits& bounds, admission& slots,
                                     simulation_jobs& jobs)
    : db_(db), bounds_(bounds), slots_(slots), jobs_(jobs) {}

// What a run may hold: samples (those its duration gives, at most
// max_samples) × agents.
long simulation_runner::held_sample_agents(const simulation_setup& setup) {
  const core::simulation_options& o = setup.options;
  const double by_duration = std::ceil(o.duration / o.sample_interval) + 1.0;
  const double samples = std::min(by_duration, static_cast<double>(o.max_samples));
  return static_cast<long>(samples) * std::max<long>(1, setup.dynamics.size());
}

void apply_run_limits(simulation_setup& setup, const limits& bounds) {
  core::simulation_options& o = setup.options;
  const long n = std::max<long>(1, setup.dynamics.size());
  check_sample_agents(o.duration, o.sample_interval, n, bounds);
  o.max_samples = std::min(o.max_samples, std::max<long>(1, bounds.max_sample_agents / n));
  o.max_steps = std::min(o.max_steps, std::max<long>(1, bounds.max_agent_steps / n));
}

void simulation_runner::apply_limits(simulation_setup& setup) const {
  apply_run_limits(setup, bounds_);
}

simulation_runner::started_run simulation_runner::start(run_kind kind,
                                                        const simulation_setup& setup,
                                                        const json& extra, body_fn body,
                                                        finished_fn finished) {
  const int max =
      kind == run_kind::live ? bounds_.max_live_runs : bounds_.max_concurrent_simulations;
  auto slot = std::make_shared<simulation_slot>(slots_, max, kind, held_sample_agents(setup),
                                                bounds_.max_held_sample_agents);
  const json request = setup.description;
  json running = {{"status", "running"}, {"progress", 0.0}, {"request", request}};
  running.update(extra);
  // On disk with the run's first durable commit (a trajectory chunk, its
  // end) or its 202 (store::durability), under this server's lease.
  const std::string id = db_.create_run("simulations", running, jobs_.ownership());
  const double duration = setup.options.duration;
  const long step_cap = setup.options.max_steps;
  const int n = setup.dynamics.size();
  const limits& bounds = bounds_;
  store& db = db_;
  const std::string owner = jobs_.ownership().owner;
  auto work = [&db, &bounds, id, owner, request, extra, duration, step_cap, n, slot,
               body = std::move(body),
               finished = std::move(finished)](simulation_jobs::job& job) mutable {
    compute_budget budget(bounds, nullptr, &job.cancel);
    trajectory_writer trajectory(db, id);
    context ctx{job, budget, {}};
    ctx.sink = [&trajectory](const core::simulation_sample& s) { trajectory.append(s); };
    // A cancel before the first sample has nothing to keep: it interrupts.
    ctx.stop = core::interrupt([&ctx, &budget] {
      const compute_budget::verdict v = budget.check();
      return v == compute_budget::verdict::deadline ||
             (v == compute_budget::verdict::cancelled && !ctx.sampling);
    });
    std::optional<api_error> problem;
    json doc;
    try {
      const auto begin = clock::now();
      output out = body(ctx);
      json summary = summary_json(out.result.summary);
      summary["wall_time_ms"] =
          std::chrono::duration<double, std::milli>(clock::now() - begin).count();
      std::vector<core::simulation_sample>& samples = out.result.samples;
      std::optional<trajectory_writer::last_chunk> last = trajectory.take_last();
      const std::size_t count = samples.size();
      const double progress = samples.empty() ? 0.0 : samples.back().t / duration;
      std::vector<core::simulation_sample>().swap(samples);  // what the slot held is freed
      // The slot is free before the final state shows: a client who sees
      // the run finished also sees the slot free.
      slot.reset();
      json fields = extra;
      fields.update(out.extra);
      explain_step_limit(out.result.summary, step_cap, n, bounds, fields);
      explain_shutdown(out.result.summary, job, fields);
      doc = store_result(db, id, out.result.summary.stop, count, progress, std::move(summary),
                         request, fields, std::move(last), job);
    } catch (const std::exception& e) {
      trajectory.abandon();
      const bool stopped = dynamic_cast<const core::interrupted*>(&e) != nullptr;
      problem = stopped ? budget.interrupted_problem() : current_problem();
      const bool cancelled = stopped && budget.check() == compute_budget::verdict::cancelled;
      const bool shutdown = cancelled && job.stopped_by_server();
      if (shutdown) {
        problem = api_error(503, "shutting-down", "Service Unavailable",
                            std::string(interrupted_run_detail));
      }
      slot.reset();
      doc = {{"status", shutdown    ? "interrupted"
                        : cancelled ? "cancelled"
                                    : "failed"},
             {"progress", job.progress.load()},
             {"detail", shutdown  ? std::string(interrupted_run_detail)
                        : stopped ? budget.stop_detail()
                                  : std::string(e.what())},
             {"request", request}};
      doc.update(extra);
      try {
        if (job.cause() != simulation_jobs::stop_cause::lease_lost) {
          db.replace("simulations", id, doc);
        }
      } catch (const std::exception&) {
        // the store failed too: the document is still handed back
      }
    }
    release_lease(db, id, owner);
    doc["id"] = id;
    job.document = doc;
    if (finished) finished(doc, problem);
  };
  return {id, jobs_.start(id, std::move(work), simulation_jobs::lease::held)};
}

}  // namespace formation::api
