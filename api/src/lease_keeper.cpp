#include "formation/api/lease_keeper.hpp"

#include <algorithm>
#include <chrono>
#include <exception>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace formation::api {

lease_keeper::lease_keeper(store& db, simulation_jobs& jobs, std::string_view abandoned_detail,
                           claims_fn sweep_claims)
    : db_(db),
      jobs_(jobs),
      abandoned_detail_(abandoned_detail),
      sweep_claims_(std::move(sweep_claims)) {}

void lease_keeper::start() {
  if (!thread_.joinable()) thread_ = std::thread([this] { loop(); });
}

lease_keeper::~lease_keeper() {
  {
    const std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

double lease_keeper::period_seconds(double lease_seconds) noexcept {
  return std::clamp(lease_seconds / 4.0, 0.01, 1.0);
}

bool lease_keeper::round() {
  const store::lease& holder = jobs_.ownership();
  try {
    const auto running = jobs_.leased();
    std::vector<store::run_progress> progress;
    progress.reserve(running.size());
    for (const auto& [id, job] : running) progress.push_back({id, job->progress.load()});
    const store::renewal renewed = db_.renew_leases(holder, progress);
    const std::map<std::string, std::shared_ptr<simulation_jobs::job>> by_id(running.begin(),
                                                                             running.end());
    for (const std::string& id : renewed.cancel_requested) {
      by_id.at(id)->request_cancel(simulation_jobs::stop_cause::client);
    }
    for (const std::string& id : renewed.lost) {
      by_id.at(id)->request_cancel(simulation_jobs::stop_cause::lease_lost);
    }
    if (sweep_claims_) db_.renew_sweep_runs(holder, sweep_claims_());
    // This server's own runs are never found here: their leases were just
    // renewed, and a lost one is stopped above.
    (void)db_.interrupt_abandoned_runs("simulations", abandoned_detail_, "");
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

void lease_keeper::loop() {
  const auto period = std::chrono::duration<double>(period_seconds(jobs_.ownership().seconds));
  std::unique_lock lock(mutex_);
  while (!stopping_) {
    lock.unlock();
    round();
    lock.lock();
    wake_.wait_for(lock, period, [this] { return stopping_; });
  }
}

}  // namespace formation::api
