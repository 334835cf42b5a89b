#include "formation/api/sweep_workers.hpp"

#include <algorithm>
#include <chrono>
#include <exception>

#include "formation/api/compute_budget.hpp"
#include "formation/api/problem.hpp"
#include "formation/api/simulation_json.hpp"
#include "formation/api/simulation_runner.hpp"
#include "formation/api/sweep_aggregate.hpp"
#include "formation/api/trajectory_store.hpp"
#include "formation/core/error.hpp"

namespace formation::api {
namespace {

using clock = std::chrono::steady_clock;

// The run stored as a simulation of its own, its trajectory with it: the
// "running" document under this server's lease (so that a server killed
// while it writes leaves it to be interrupted), the chunks, then the final
// document. Its id.
std::string store_run(store& db, const store::lease& holder, const simulation_setup& setup,
                      const core::simulation_result& r, const json& summary,
                      const store::sweep_claim& claim) {
  const json sweep = {{"id", claim.sweep_id}, {"index", claim.index}};
  std::string id = db.create_run(
      "simulations",
      {{"status", "running"}, {"progress", 0.0}, {"request", setup.description}, {"sweep", sweep}},
      holder);
  try {
    store_trajectory(db, id, r.samples);
    const double duration = setup.options.duration;
    db.replace("simulations", id,
               {{"status", std::string(core::to_string(r.summary.stop))},
                {"progress", r.samples.empty() ? 0.0 : r.samples.back().t / duration},
                {"summary", summary},
                {"samples", r.samples.size()},
                {"request", setup.description},
                {"sweep", sweep}});
    db.release_lease(id, holder.owner);
  } catch (...) {
    db.remove("simulations", id);
    throw;
  }
  return id;
}

}  // namespace

sweep_workers::sweep_workers(store& db, const limits& bounds, store::lease holder, int threads,
                             double idle_seconds)
    : db_(db), bounds_(bounds), holder_(std::move(holder)), idle_seconds_(idle_seconds) {
  for (int i = 0; i < threads; ++i) threads_.emplace_back([this] { serve(); });
  if (threads > 0) threads_.emplace_back([this] { watch(); });
  if (threads > 0 && db_.announces_sweeps()) threads_.emplace_back([this] { listen(); });
}

sweep_workers::~sweep_workers() {
  {
    const std::lock_guard lock(mutex_);
    stopping_ = true;
    for (const in_hand& h : claims_) h.stop->store(true);
  }
  wake_.notify_all();
  for (std::thread& t : threads_) t.join();
}

void sweep_workers::wake() {
  {
    const std::lock_guard lock(mutex_);
    ++wakes_;
  }
  wake_.notify_all();
}

std::vector<store::sweep_claim> sweep_workers::claims() {
  const std::lock_guard lock(mutex_);
  std::vector<store::sweep_claim> out;
  out.reserve(claims_.size());
  for (const in_hand& h : claims_) out.push_back(h.claim);
  return out;
}

void sweep_workers::serve() {
  const auto idle = std::chrono::duration<double>(idle_seconds_);
  std::unique_lock lock(mutex_);
  while (!stopping_) {
    const std::uint64_t seen = wakes_;
    lock.unlock();
    std::optional<store::sweep_claim> claim;
    try {
      claim = db_.claim_sweep_run(holder_);
    } catch (const std::exception&) {
      // the store is unreachable: look again later
    }
    if (claim) (void)compute(*claim);
    lock.lock();
    if (!claim) wake_.wait_for(lock, idle, [&] { return stopping_ || wakes_ != seen; });
  }
}

void sweep_workers::listen() {
  const auto idle = std::chrono::duration<double>(idle_seconds_);
  while (!stopping_) {
    bool failed = false;
    try {
      if (db_.wait_for_queued_sweeps(idle_seconds_)) wake();
    } catch (const std::exception&) {
      failed = true;  // the database is unreachable: the workers' polling goes on
    }
    if (failed) {
      std::unique_lock lock(mutex_);
      wake_.wait_for(lock, idle, [this] { return stopping_.load(); });
    }
  }
}

void sweep_workers::watch() {
  const auto period = std::chrono::duration<double>(idle_seconds_);
  std::unique_lock lock(mutex_);
  while (!stopping_) {
    const std::vector<in_hand> hand = claims_;
    lock.unlock();
    for (const in_hand& h : hand) {
      try {
        const std::optional<json> sweep = db_.get("sweeps", h.claim.sweep_id);
        if (!sweep || sweep->value("status", std::string()) == "cancelled") h.stop->store(true);
      } catch (const std::exception&) {
        // the store is unreachable: look again next period
      }
    }
    lock.lock();
    wake_.wait_for(lock, period, [this] { return stopping_.load(); });
  }
}

std::optional<bool> sweep_workers::compute(const store::sweep_claim& claim) {
  const auto stop = std::make_shared<std::atomic<bool>>(false);
  {
    const std::lock_guard lock(mutex_);
    stop->store(stopping_.load());
    claims_.push_back({claim, stop});
  }
  std::optional<json> result = result_of(claim, *stop);
  std::optional<bool> recorded;
  if (result) {
    try {
      recorded = db_.complete_sweep_run(claim, holder_.owner, *result);
    } catch (const std::exception&) {
      recorded = false;  // the claim expires and the run is claimed again
    }
    // Another attempt records the run: the simulation this one stored goes.
    if (!*recorded && result->contains("simulation_id")) {
      try {
        db_.remove("simulations", (*result)["simulation_id"].get<std::string>());
      } catch (const std::exception&) {
        // left to be deleted by hand; the sweep does not name it
      }
    }
  }
  const std::lock_guard lock(mutex_);
  claims_.erase(std::remove_if(claims_.begin(), claims_.end(),
                               [&](const in_hand& h) { return h.stop == stop; }),
                claims_.end());
  return recorded;
}

std::optional<json> sweep_workers::result_of(const store::sweep_claim& claim,
                                             const std::atomic<bool>& stop) {
  const std::optional<json> doc = db_.get("sweeps", claim.sweep_id);
  if (!doc) return json::object();  // removed: nothing will be recorded
  json parameters = json::object();
  try {
    const sweep_spec spec = sweep_from_request(doc->at("request"), bounds_);
    sweep_spec::run run = spec.make_run(claim.index);
    parameters = run.parameters;
    if (doc->value("status", std::string()) == "cancelled") {
      return sweep_run_failure(claim.index, parameters, "cancelled", "the sweep was cancelled");
    }
    const compute_budget budget(bounds_, nullptr, &stop);
    const auto begin = clock::now();
    return budget.run([&] {
      simulation_setup setup = simulation_from_request(run.body, db_, bounds_, budget.interrupt());
      apply_run_limits(setup, bounds_);  // as for POST /api/v1/simulations
      setup.options.stop = budget.interrupt();
      const core::simulation_result r =
          core::simulate(setup.dynamics, setup.initial, setup.options);
      const double ms = std::chrono::duration<double, std::milli>(clock::now() - begin).count();
      json result =
          sweep_run_result(claim.index, parameters, r.summary, ms, spec.convergence_threshold);
      if (spec.store_trajectories) {
        json summary = summary_json(r.summary);
        summary["wall_time_ms"] = ms;
        result["simulation_id"] = store_run(db_, holder_, setup, r, summary, claim);
      }
      return result;
    });
  } catch (const std::exception& e) {
    if (stopping_) return std::nullopt;
    if (stop) {
      return sweep_run_failure(claim.index, parameters, "cancelled",
                               "the sweep was cancelled while this run computed");
    }
    return sweep_run_failure(claim.index, parameters, "failed", e.what());
  }
}

}  // namespace formation::api
