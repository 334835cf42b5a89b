#pragma once
// The formation server's HTTP API as a function from request to response:
// every route of the OpenAPI document, over a store. The transport (server/)
// only moves bytes; tests call handle() directly.
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "formation/api/admission.hpp"
#include "formation/api/lease_keeper.hpp"
#include "formation/api/limits.hpp"
#include "formation/api/metrics.hpp"
#include "formation/api/router.hpp"
#include "formation/api/simulation_jobs.hpp"
#include "formation/api/static_files.hpp"
#include "formation/api/store.hpp"
#include "formation/api/sweep_workers.hpp"

namespace formation::api {

class service {
 public:
  // Runs are computed under `ownership`'s name and leases (lease_keeper.hpp).
  // Simulations left "running" by an earlier process of that name, or by a
  // server whose lease expired, become "interrupted".
  explicit service(store& db, limits bounds = {}, const store::lease& ownership = {"local", 10.0});
  service(const service&) = delete;
  service& operator=(const service&) = delete;

  [[nodiscard]] response handle(const request& r) const { return router_.handle(r); }
  [[nodiscard]] const router& routes() const noexcept { return router_; }
  router& routes() noexcept { return router_; }
  [[nodiscard]] api::metrics& metrics() noexcept { return metrics_; }
  [[nodiscard]] api::admission& admission() noexcept { return admission_; }
  [[nodiscard]] const limits& bounds() const noexcept { return bounds_; }
  [[nodiscard]] store& db() noexcept { return db_; }
  [[nodiscard]] simulation_jobs& jobs() noexcept { return jobs_; }
  [[nodiscard]] sweep_workers& sweeps() noexcept { return sweeps_; }

  // GET of any other path outside /api/ serves the files under root (the
  // browser viewer, clients/web). Throws std::invalid_argument when root is
  // not a directory.
  void serve_files(const std::filesystem::path& root);

  // GET /readyz asks `probe` why the server is not ready (empty: it is),
  // besides checking that the store takes a write. Set before serving.
  void set_readiness_probe(std::function<std::vector<std::string>()> probe);

  // What start-up passed over (stored documents it could not read), to log.
  [[nodiscard]] const std::vector<std::string>& startup_warnings() const noexcept {
    return startup_warnings_;
  }

 private:
  void mark_interrupted_runs();
  void summarize_transforms();

  store& db_;
  limits bounds_;
  api::admission admission_;
  api::metrics metrics_{admission_};
  router router_;
  std::optional<static_files> files_;
  std::vector<std::string> startup_warnings_;
  std::function<std::vector<std::string>()> readiness_probe_;
  simulation_jobs jobs_;
  sweep_workers sweeps_;
  // Last: it stops renewing first; the sweep workers are then stopped and
  // joined, and the jobs cancelled and joined.
  lease_keeper keeper_;
};

}  // namespace formation::api
