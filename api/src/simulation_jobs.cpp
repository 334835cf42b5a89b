#include "formation/api/simulation_jobs.hpp"

#include <vector>

namespace formation::api {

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
                                                             std::function<void(job&)> work,
                                                             lease leased) {
  auto j = std::make_shared<job>();
  j->leased = leased == lease::held;
  auto done = std::make_shared<std::promise<void>>();
  j->finished = done->get_future().share();
  const std::lock_guard lock(mutex_);
  join_exited();
  j->server_stopping_ = shutting_down_;
  if (stopping_ == stop_cause::shutdown) j->request_cancel(stop_cause::shutdown);
  running_[id] = j;
  pending_.push_back({id, j, std::move(done), std::move(work)});
  // Each task waiting needs a thread of its own waiting for it.
  if (static_cast<int>(pending_.size()) > idle_) {
    std::thread t([this] { serve(); });
    const std::thread::id key = t.get_id();
    threads_.emplace(key, std::move(t));
  } else {
    changed_.notify_all();
  }
  return j;
}

void simulation_jobs::serve() {
  std::unique_lock lock(mutex_);
  for (;;) {
    ++idle_;
    changed_.wait(lock, [this] { return !pending_.empty() || closing_; });
    --idle_;
    if (pending_.empty()) break;  // closing
    task next = std::move(pending_.front());
    pending_.pop_front();
    lock.unlock();
    next.work(*next.j);  // work catches its own failures
    lock.lock();
    running_.erase(next.id);
    next.done->set_value();
    changed_.notify_all();
    if (idle_ >= max_idle) break;
  }
  exited_.push_back(std::this_thread::get_id());
}

void simulation_jobs::join_exited() {
  for (const std::thread::id& id : exited_) {
    const auto found = threads_.find(id);
    if (found == threads_.end()) continue;
    found->second.join();  // it has ended, or is about to return
    threads_.erase(found);
  }
  exited_.clear();
}

std::shared_ptr<simulation_jobs::job> simulation_jobs::find(const std::string& id) {
  const std::lock_guard lock(mutex_);
  const auto found = running_.find(id);
  return found == running_.end() ? nullptr : found->second;
}

std::vector<std::pair<std::string, std::shared_ptr<simulation_jobs::job>>>
simulation_jobs::leased() {
  std::vector<std::pair<std::string, std::shared_ptr<job>>> out;
  const std::lock_guard lock(mutex_);
  for (const auto& [id, j] : running_) {
    if (j->leased) out.emplace_back(id, j);
  }
  return out;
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
  std::unique_lock lock(mutex_);
  changed_.wait(lock, [this] { return running_.empty(); });
}

void simulation_jobs::cancel_all_and_join(stop_cause cause) {
  cancel_all(cause);
  join_all();
}

simulation_jobs::~simulation_jobs() {
  cancel_all_and_join(stop_cause::shutdown);
  std::map<std::thread::id, std::thread> threads;
  {
    const std::lock_guard lock(mutex_);
    closing_ = true;
    threads.swap(threads_);
    exited_.clear();
  }
  changed_.notify_all();
  for (auto& [id, t] : threads) t.join();
}

}  // namespace formation::api
