#pragma once
// Simulations run on threads of their own, so that a long run can answer
// 202 and be watched (progress) or cancelled while it computes. A thread
// that has finished its job waits for the next one (up to max_idle of them
// wait), so that a short run does not pay for a thread's creation. The
// service owns one registry; its destructor cancels and joins every job.
#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "formation/api/json_codec.hpp"
#include "formation/api/store.hpp"

namespace formation::api {

class simulation_jobs {
 public:
  // Who asked a job to stop: its client (DELETE through any server, a
  // disconnection), the server, stopping (a run it stops is stored
  // "interrupted", not "cancelled"), or the loss of the run's lease: another
  // server found it abandoned and stored it "interrupted", so that this one
  // stores nothing more for it. The first request to stop a job decides.
  enum class stop_cause { none, client, shutdown, lease_lost };

  // NOLINTNEXTLINE(bugprone-exception-escape): see docs/testing.md, "Static analysis"
  struct job {
    std::atomic<double> progress{0.0};  // simulated time / duration
    std::atomic<bool> cancel{false};
    std::shared_future<void> finished;
    bool leased = false;  // set before the job is findable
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
      return c == stop_cause::shutdown || c == stop_cause::lease_lost ||
             (c == stop_cause::none && server_stopping_.load());
    }

   private:
    friend class simulation_jobs;
    std::atomic<stop_cause> cause_{stop_cause::none};
    std::atomic<bool> server_stopping_{false};
    std::mutex waker_mutex_;
    std::function<void()> waker_;
  };

  // Jobs run under `ownership`: this server's name, and the length of the
  // leases it takes on their documents (store::lease, lease_keeper.hpp).
  explicit simulation_jobs(store::lease ownership = {"local", 10.0})
      : ownership_(std::move(ownership)) {}
  ~simulation_jobs();
  simulation_jobs(const simulation_jobs&) = delete;
  simulation_jobs& operator=(const simulation_jobs&) = delete;

  // Whether a job is a run whose document holds this server's lease
  // (lease_keeper.hpp renews it), or other work (a replay).
  enum class lease { held, none };
  // Runs work(job) on a thread of its own (an idle one, or a new one); the
  // job is findable until it finishes.
  std::shared_ptr<job> start(const std::string& id, std::function<void(job&)> work,
                             lease leased = lease::none);
  [[nodiscard]] std::shared_ptr<job> find(const std::string& id);
  // Every job running now whose run holds this server's lease, by id.
  [[nodiscard]] std::vector<std::pair<std::string, std::shared_ptr<job>>> leased();
  [[nodiscard]] const store::lease& ownership() const noexcept { return ownership_; }
  // The server has begun to stop (its grace): jobs running and started from
  // now on are marked, not asked to stop (job::stopped_by_server).
  void begin_shutdown();
  // Asks every running job to stop, without waiting for it. With
  // stop_cause::shutdown the jobs started afterwards are asked at once too.
  void cancel_all(stop_cause cause = stop_cause::client);
  // The same, and waits; the destructor's, with stop_cause::shutdown.
  void cancel_all_and_join(stop_cause cause = stop_cause::client);
  // Waits until no job runs.
  void join_all();

  // Threads that wait for a job at most; one that finishes a job beyond
  // them ends.
  static constexpr int max_idle = 8;

 private:
  struct task {
    std::string id;
    std::shared_ptr<job> j;
    std::shared_ptr<std::promise<void>> done;
    std::function<void(job&)> work;
  };
  void serve();        // a thread's loop: the tasks handed to it, one at a time
  void join_exited();  // with mutex_ held

  const store::lease ownership_;
  std::mutex mutex_;
  std::condition_variable changed_;  // a task was handed over, a job ended, or closing
  std::map<std::string, std::shared_ptr<job>> running_;
  std::deque<task> pending_;  // handed over, not yet taken
  std::map<std::thread::id, std::thread> threads_;
  std::vector<std::thread::id> exited_;     // threads that ended, to join
  int idle_ = 0;                            // threads waiting for a task
  bool closing_ = false;                    // the destructor: threads end
  bool shutting_down_ = false;              // begin_shutdown() was called
  stop_cause stopping_ = stop_cause::none;  // set by a shutdown
};

}  // namespace formation::api
