#pragma once
// Simulations run on threads of their own, so that a long run can answer
// 202 and be watched (progress) or cancelled while it computes. The service
// owns one registry; its destructor cancels and joins every job.
#include <atomic>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "formation/api/json_codec.hpp"

namespace formation::api {

class simulation_jobs {
 public:
  // Who asked a job to stop: its client (DELETE, a disconnection), or the
  // server, stopping (a run it stops is stored "interrupted", not
  // "cancelled"). The first request to stop a job decides.
  enum class stop_cause { none, client, shutdown };

  struct job {
    std::atomic<double> progress{0.0};  // simulated time / duration
    std::atomic<bool> cancel{false};
    std::shared_future<void> finished;
    // A simulation's stored document, set by the work before `finished` is
    // ready (so that whoever waited on it need not read the store again).
    json document;

    // Sets cancel and wakes the work if it is waiting (a paused stream).
    void request_cancel(stop_cause cause = stop_cause::client);
    void set_waker(std::function<void()> wake);
    [[nodiscard]] stop_cause cause() const noexcept { return cause_.load(); }
    // Whether the server stopped this job: asked with stop_cause::shutdown,
    // or ended by the transport (a live stream's connection closed by the
    // stop) after begin_shutdown() with no one else having asked.
    [[nodiscard]] bool stopped_by_server() const noexcept {
      const stop_cause c = cause_.load();
      return c == stop_cause::shutdown || (c == stop_cause::none && server_stopping_.load());
    }

   private:
    friend class simulation_jobs;
    std::atomic<stop_cause> cause_{stop_cause::none};
    std::atomic<bool> server_stopping_{false};
    std::mutex waker_mutex_;
    std::function<void()> waker_;
  };

  simulation_jobs() = default;
  ~simulation_jobs();
  simulation_jobs(const simulation_jobs&) = delete;
  simulation_jobs& operator=(const simulation_jobs&) = delete;

  // Runs work(job) on a new thread; the job is findable until it finishes.
  std::shared_ptr<job> start(const std::string& id, std::function<void(job&)> work);
  [[nodiscard]] std::shared_ptr<job> find(const std::string& id);
  // The server has begun to stop (its grace): jobs running and started from
  // now on are marked, not asked to stop (job::stopped_by_server).
  void begin_shutdown();
  // Asks every running job to stop, without waiting for it. With
  // stop_cause::shutdown the jobs started afterwards are asked at once too.
  void cancel_all(stop_cause cause = stop_cause::client);
  // The same, and waits; the destructor's, with stop_cause::shutdown.
  void cancel_all_and_join(stop_cause cause = stop_cause::client);
  // Waits for every job (started before the call) to finish.
  void join_all();

 private:
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<job>> running_;
  std::map<std::string, std::thread> threads_;
  bool shutting_down_ = false;              // begin_shutdown() was called
  stop_cause stopping_ = stop_cause::none;  // set by a shutdown
};

}  // namespace formation::api
