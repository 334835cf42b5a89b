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
  struct job {
    std::atomic<double> progress{0.0};  // simulated time / duration
    std::atomic<bool> cancel{false};
    std::shared_future<void> finished;
    // A simulation's stored document, set by the work before `finished` is
    // ready (so that whoever waited on it need not read the store again).
    json document;

    // Sets cancel and wakes the work if it is waiting (a paused stream).
    void request_cancel();
    void set_waker(std::function<void()> wake);

   private:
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
  // Asks every running job to stop, without waiting for it.
  void cancel_all();
  void cancel_all_and_join();
  // Waits for every job (started before the call) to finish.
  void join_all();

 private:
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<job>> running_;
  std::map<std::string, std::thread> threads_;
};

}  // namespace formation::api
