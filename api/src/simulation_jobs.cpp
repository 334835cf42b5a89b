#include "formation/api/simulation_jobs.hpp"

#include <vector>

namespace formation::api {

simulation_jobs::~simulation_jobs() { cancel_all_and_join(stop_cause::shutdown); }

void simulation_jobs::job::request_cancel(stop_cause cause) {
  stop_cause none = stop_cause::none;
  cause_.compare_exchange_strong(none, cause);  // before cancel: whoever sees cancel sees why
  cancel = true;
  std::function<void()> wake;
  {
    const std::lock_guard lock(waker_mutex_);
    wake = waker_;
  }
  if (wake) wake();
}

void simulation_jobs::job::set_waker(std::function<void()> wake) {
  const std::lock_guard lock(waker_mutex_);
  waker_ = std::move(wake);
}

std::shared_ptr<simulation_jobs::job> simulation_jobs::start(const std::string& id,
                                                             std::function<void(job&)> work) {
  auto j = std::make_shared<job>();
  auto promise = std::make_shared<std::promise<void>>();
  j->finished = promise->get_future().share();
  const std::lock_guard lock(mutex_);
  // Threads of finished jobs are joined here, as new ones start.
  for (auto it = threads_.begin(); it != threads_.end();) {
    if (!running_.contains(it->first)) {
      it->second.join();
      it = threads_.erase(it);
    } else {
      ++it;
    }
  }
  j->server_stopping_ = shutting_down_;
  if (stopping_ == stop_cause::shutdown) j->request_cancel(stop_cause::shutdown);
  running_[id] = j;
  threads_[id] = std::thread([this, id, j, promise, work = std::move(work)] {
    work(*j);  // work catches its own failures
    {
      const std::lock_guard inner(mutex_);
      running_.erase(id);
    }
    promise->set_value();
  });
  return j;
}

std::shared_ptr<simulation_jobs::job> simulation_jobs::find(const std::string& id) {
  const std::lock_guard lock(mutex_);
  const auto found = running_.find(id);
  return found == running_.end() ? nullptr : found->second;
}

void simulation_jobs::begin_shutdown() {
  const std::lock_guard lock(mutex_);
  shutting_down_ = true;
  for (auto& [id, j] : running_) j->server_stopping_ = true;
}

void simulation_jobs::cancel_all(stop_cause cause) {
  const std::lock_guard lock(mutex_);
  if (cause == stop_cause::shutdown) stopping_ = cause;
  for (auto& [id, j] : running_) j->request_cancel(cause);
}

void simulation_jobs::join_all() {
  std::map<std::string, std::thread> threads;
  {
    const std::lock_guard lock(mutex_);
    threads.swap(threads_);
  }
  for (auto& [id, t] : threads) t.join();
}

void simulation_jobs::cancel_all_and_join(stop_cause cause) {
  std::map<std::string, std::thread> threads;
  {
    const std::lock_guard lock(mutex_);
    if (cause == stop_cause::shutdown) stopping_ = cause;
    for (auto& [id, j] : running_) j->request_cancel(cause);
    threads.swap(threads_);
  }
  for (auto& [id, t] : threads) t.join();
}

}  // namespace formation::api
