#include "formation/api/stream_service.hpp"

#include <atomic>

#include "formation/api/problem.hpp"
#include "formation/api/simulation_runner.hpp"

namespace formation::api::stream {
namespace {

// The last message of a stream whose producer threw (in a catch block).
ending failure() {
  const api_error problem = current_problem();
  return {error_message(problem), problem.status() >= 500};
}

// Counts a producer in /metrics while it runs.
class producer_count {
 public:
  explicit producer_count(metrics& m) : metrics_(m) { metrics_.producer_started(); }
  ~producer_count() { metrics_.producer_finished(); }
  producer_count(const producer_count&) = delete;
  producer_count& operator=(const producer_count&) = delete;

 private:
  metrics& metrics_;
};

// A replay's thread is a job of its own, under a name no simulation has.
std::string replay_job_name(const std::string& id) {
  static std::atomic<long> next{0};
  return "replay:" + id + ":" + std::to_string(next++);
}

}  // namespace

live_stream start_live(service& s, const start& message, const std::shared_ptr<pacer>& clock,
                       emit_fn emit, done_fn done, const ready_fn& ready) {
  simulation_runner runner(s.db(), s.bounds(), s.admission(), s.jobs());
  const compute_budget setup_budget(s.bounds());
  runner.admit(message.simulation, setup_budget);
  simulation_setup setup = setup_budget.run([&] {
    return simulation_from_request(message.simulation, s.db(), s.bounds(),
                                   setup_budget.interrupt());
  });
  runner.apply_limits(setup);
  auto run = std::make_shared<live_run>(std::move(setup), *clock);
  if (ready) ready(run, run->setup().dynamics.size());
  metrics& stats = s.metrics();
  const simulation_runner::started_run started = runner.start(
      run_kind::live, run->setup(), {{"source", "stream"}},
      [run, emit = std::move(emit), &stats](simulation_runner::context& ctx) {
        const producer_count counted(stats);
        live_run::outcome o = run->run(
            emit,
            [&ctx](double progress) {
              ctx.started();
              ctx.job.progress = progress;
              return !ctx.job.cancel;
            },
            &ctx.budget, ctx.stop, ctx.sink);
        simulation_runner::output out{std::move(o.result), json::object()};
        if (o.segments.size() > 1) out.extra["segments"] = std::move(o.segments);
        return out;
      },
      [done = std::move(done)](const json& doc, const std::optional<api_error>& problem) {
        if (problem) return done({error_message(*problem), problem->status() >= 500});
        done({{{"type", "summary"},
               {"simulation_id", doc.at("id")},
               {"summary", doc.at("summary")}}});
      });
  const auto& job = started.job;
  job->set_waker([clock] { clock->stop(); });
  if (job->cancel) clock->stop();  // cancelled before the waker was set
  return {started.id, run, run->setup().dynamics.size()};
}

void check_live(service& s, const json& simulation) {
  const simulation_runner runner(s.db(), s.bounds(), s.admission(), s.jobs());
  runner.admit(simulation, compute_budget(s.bounds()));
  simulation_setup setup = simulation_from_request(simulation, s.db(), s.bounds());
  runner.apply_limits(setup);
}

void start_replay(service& s, const std::string& id, const std::shared_ptr<pacer>& clock,
                  emit_fn emit, done_fn done) {
  auto stored = std::make_shared<stored_run>(load_stored_run(s.db(), id).value_or(stored_run{}));
  if (stored->id.empty()) throw not_found("no stored trajectory for simulation \"" + id + "\"");
  const limits bounds = s.bounds();
  metrics& stats = s.metrics();
  const auto job =
      s.jobs().start(replay_job_name(id), [stored, bounds, clock, &stats, emit = std::move(emit),
                                           done = std::move(done)](simulation_jobs::job&) {
        const producer_count counted(stats);
        try {
          (void)replay(*stored, bounds, *clock, emit);
          done({{{"type", "summary"},
                 {"simulation_id", stored->id},
                 {"summary", stored->document.value("summary", json::object())}}});
        } catch (const std::exception&) {
          done(failure());
        }
      });
  job->set_waker([clock] { clock->stop(); });
  if (job->cancel) clock->stop();
}

}  // namespace formation::api::stream
