#include "formation/api/service.hpp"

#include "formation/api/simulation_runner.hpp"
#include "formation/api/transform_json.hpp"
#include "routes.hpp"

namespace formation::api {

service::service(store& db, limits bounds, const store::lease& ownership)
    : db_(db),
      bounds_(bounds),
      jobs_(ownership),
      sweeps_(db_, bounds_, ownership, bounds_.sweep_workers),
      keeper_(db_, jobs_, interrupted_run_detail, [this] { return sweeps_.claims(); }) {
  mark_interrupted_runs();
  keeper_.start();
  summarize_transforms();
  for (const std::string& id : detail::upgrade_stored_stabilizers(db_, bounds_)) {
    startup_warnings_.push_back("stabilizer " + id + " cannot be read; it is left as it is");
  }
  detail::build_route_table(
      router_, {db_, bounds_, metrics_, admission_, jobs_, &sweeps_, &readiness_probe_});
}

void service::set_readiness_probe(std::function<std::vector<std::string>()> probe) {
  readiness_probe_ = std::move(probe);
}

void service::serve_files(const std::filesystem::path& root) {
  files_ = static_files(root);  // a bad root throws here, leaving the old one
  router_.set_fallback([this](const request& r, const path_params&) { return files_->serve(r); });
}

// A run that was computing when this server last stopped cannot finish, nor
// one whose server's lease expired: say so.
void service::mark_interrupted_runs() {
  const store::status_change changed = db_.interrupt_abandoned_runs(
      "simulations", std::string(interrupted_run_detail), jobs_.ownership().owner);
  for (const std::string& id : changed.unreadable) {
    startup_warnings_.push_back("simulation " + id + " cannot be read; it is left as it is");
  }
}

// Transforms stored before listings had summaries get theirs.
void service::summarize_transforms() {
  for (const std::string& id : db_.fill_summaries("transforms", transform_summary)) {
    startup_warnings_.push_back("transform " + id + " cannot be read; it is left out of listings");
  }
}

}  // namespace formation::api
