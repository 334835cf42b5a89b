#pragma once
// The threads of this server that compute sweeps' runs (docs/deployment.md,
// "Sweeps"): each claims the next queued run from the store (whichever
// server queued it: on PostgreSQL the replicas share the queue; on SQLite
// it is this server's), builds its simulation from the sweep's stored
// request, runs it under the compute budget and records its result,
// fenced on its claim (store::complete_sweep_run). The claims in hand are
// renewed by the lease keeper (claims()), so a run longer than a lease is
// not taken from a server that still computes it. On an engine that
// announces queued sweeps (PostgreSQL's NOTIFY), a listener wakes the
// workers when any server queues one; else they look every idle period.
// A watcher stops, within an idle period, the runs in hand whose sweep was
// cancelled (on any server): they are recorded as cancelled.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "formation/api/limits.hpp"
#include "formation/api/store.hpp"
#include "formation/api/sweep_spec.hpp"

namespace formation::api {

class sweep_workers {
 public:
  // `threads` workers (0: this server computes no sweep runs) claiming
  // under `holder`; a worker that finds the queue empty looks again after
  // `idle_seconds`, or when wake() is called.
  sweep_workers(store& db, const limits& bounds, store::lease holder, int threads,
                double idle_seconds = 0.5);
  ~sweep_workers();  // the workers stop (a run in hand is not recorded) and are joined
  sweep_workers(const sweep_workers&) = delete;
  sweep_workers& operator=(const sweep_workers&) = delete;

  // A sweep was queued: idle workers look at once.
  void wake();
  // The claims being computed now.
  [[nodiscard]] std::vector<store::sweep_claim> claims();

  // One run: the claimed run computed and its result recorded. nullopt
  // (nothing recorded) when the server stops meanwhile; else whether the
  // claim was still this server's when the result came.
  std::optional<bool> compute(const store::sweep_claim& claim);

 private:
  // A claim being computed, and what stops its computation: set when the
  // server stops, and by watch() when its sweep is cancelled or gone.
  struct in_hand {
    store::sweep_claim claim;
    std::shared_ptr<std::atomic<bool>> stop;
  };

  void serve();
  void listen();  // wakes the workers when another server queues a sweep
  void watch();   // every idle period: stops the runs of cancelled sweeps
  // The run's result, nullopt when the server stopped during the run.
  std::optional<json> result_of(const store::sweep_claim& claim, const std::atomic<bool>& stop);

  store& db_;
  const limits bounds_;
  const store::lease holder_;
  const double idle_seconds_;
  std::atomic<bool> stopping_{false};
  std::mutex mutex_;
  std::condition_variable wake_;
  std::uint64_t wakes_ = 0;  // wake() calls, so that a waiting worker sees one it missed
  std::vector<in_hand> claims_;
  std::vector<std::thread> threads_;  // last: started once the members above exist
};

}  // namespace formation::api
