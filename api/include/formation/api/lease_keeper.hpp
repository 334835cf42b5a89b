#pragma once
// Keeps the runs of this server visible to every server that shares its
// database (docs/deployment.md, "Runs across replicas"). A thread that, each
// period (a quarter of the lease, at most a second):
// - renews the lease of every job running here, with its progress, which
//   the other servers show, and the claims of the sweep runs computing here;
// - stops the jobs another server was asked to cancel (a DELETE there), and
//   those whose lease this server lost (another found it expired and stored
//   the run "interrupted");
// - stores "interrupted" the runs no server computes any longer: a lease
//   that expired means that its server stopped, or lost the database, for
//   longer than the lease.
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string_view>
#include <thread>
#include <vector>

#include "formation/api/simulation_jobs.hpp"
#include "formation/api/store.hpp"

namespace formation::api {

class lease_keeper {
 public:
  // `abandoned_detail`: what a run found abandoned says (its "detail").
  // `sweep_claims`: the claims of sweep runs this server computes, renewed
  // too (sweep_workers::claims).
  using claims_fn = std::function<std::vector<store::sweep_claim>()>;
  lease_keeper(store& db, simulation_jobs& jobs, std::string_view abandoned_detail,
               claims_fn sweep_claims = {});
  ~lease_keeper();  // the thread ends and is joined
  // Starts the thread (once): after the server's start-up has interrupted
  // the runs it found, so that it alone reports those.
  void start();
  lease_keeper(const lease_keeper&) = delete;
  lease_keeper& operator=(const lease_keeper&) = delete;

  // One round, as the thread does it: false when the store failed (the
  // next round tries again; a lease outlives a few failed rounds).
  bool round();

  // The time between rounds for leases of `lease_seconds`.
  [[nodiscard]] static double period_seconds(double lease_seconds) noexcept;

 private:
  void loop();

  store& db_;
  simulation_jobs& jobs_;
  const std::string abandoned_detail_;
  const claims_fn sweep_claims_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace formation::api
