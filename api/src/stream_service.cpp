#include "formation/api/stream_service.hpp"

#include <atomic>
#include <chrono>

#include "formation/api/problem.hpp"

namespace formation::api::stream {
namespace {

json error_message(const api_error& e) {
  return {{"type", "error"}, {"problem", json::parse(problem_response(e).body)}};
}

// The last message of a stream whose producer threw.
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

live_stream start_live(service& s, const start& message, std::shared_ptr<pacer> clock,
                       emit_fn emit, done_fn done) {
  store& db = s.db();
  auto run = std::make_shared<live_run>(
      simulation_from_request(message.simulation, db, s.bounds()), *clock);
  const json request = run->setup().description;
  const std::string id = db.create(
      "simulations",
      {{"status", "running"}, {"progress", 0.0}, {"request", request}, {"source", "stream"}});
  live_stream out{id, run, run->setup().dynamics.size()};
  metrics& stats = s.metrics();
  const auto job = s.jobs().start(id, [&db, &stats, id, run, clock, request,
                                       emit = std::move(emit),
                                       done = std::move(done)](simulation_jobs::job& j) {
    const producer_count counted(stats);
    try {
      const auto begin = std::chrono::steady_clock::now();
      live_run::outcome o = run->run(emit, [&j](double progress) {
        j.progress = progress;
        return !j.cancel;
      });
      json summary = summary_json(o.result.summary);
      summary["wall_time_ms"] =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin)
              .count();
      json extra = {{"source", "stream"}};
      if (o.segments.size() > 1) extra["segments"] = o.segments;
      store_finished_run(db, id, o.result, summary, request, run->setup().options.duration,
                         std::move(extra));
      done({{{"type", "summary"}, {"simulation_id", id}, {"summary", std::move(summary)}}});
    } catch (const std::exception& e) {
      db.replace("simulations", id,
                 {{"status", "failed"}, {"detail", e.what()}, {"request", request},
                  {"source", "stream"}});
      done(failure());
    }
  });
  job->set_waker([clock] { clock->stop(); });
  if (job->cancel) clock->stop();  // cancelled before the waker was set
  return out;
}

void start_replay(service& s, const std::string& id, std::shared_ptr<pacer> clock, emit_fn emit,
                  done_fn done) {
  auto stored = std::make_shared<stored_run>(
      load_stored_run(s.db(), id).value_or(stored_run{}));
  if (stored->id.empty()) throw not_found("no stored trajectory for simulation \"" + id + "\"");
  const limits bounds = s.bounds();
  metrics& stats = s.metrics();
  const auto job = s.jobs().start(replay_job_name(id), [stored, bounds, clock, &stats,
                                                        emit = std::move(emit),
                                                        done = std::move(done)](
                                                           simulation_jobs::job&) {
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
