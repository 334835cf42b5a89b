// Runs across servers that share a database (lease_keeper.hpp): two
// services on one SQLite file stand for two replicas. A run computed by one
// shows its progress through the other and is cancelled through it; a run
// whose lease another server ended stores nothing more; start-up interrupts
// only what no live server computes.
#include <gtest/gtest.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "api_test_support.hpp"
#include "formation/api/lease_keeper.hpp"
#include "formation/api/service.hpp"
#include "formation/api/sqlite_store.hpp"
#include "support/scratch_directory.hpp"

namespace {

using namespace formation;
using formation::test::body_of;
using formation::test::header;
using nlohmann::json;

// A database file of the test's own.
class shared_file {
 public:
  [[nodiscard]] std::string path() const { return (dir_.path() / "formation.sqlite").string(); }

 private:
  formation::test::scratch_directory dir_{"formation-leases"};
};

// A server on the shared file: its own connection, name and leases of
// `lease_seconds`, answering 202 at once.
struct replica {
  replica(const shared_file& file, const std::string& name, double lease_seconds = 0.4)
      : db(file.path()), service(db, background(), {name, lease_seconds}) {}
  static api::limits background() {
    api::limits l;
    l.sync_budget_ms = 0;
    return l;
  }
  api::response call(const std::string& method, const std::string& target, const json& body = {}) {
    return service.handle({method, target, "application/json", body.is_null() ? "" : body.dump()});
  }
  api::sqlite_store db;
  api::service service;
};

// A run far longer than any test: it ends when it is cancelled.
json endless_run() {
  json z = json::array();
  for (int i = 0; i < 6; ++i) z.push_back({1.5 * i - 3.0, -4.0});
  return {{"transform", {{"kind", "paper_hexagon"}}},
          {"formation", {{"shape", {{"kind", "paper_hexagon"}, {"side", 2}}}}},
          {"initial", {{"positions", z}}},
          {"duration", 100000},
          {"sample_interval", 1}};
}

// The run's document through `server` once done(document) holds, or after
// 20 s.
template <class Done>
json wait_for(replica& server, const std::string& location, Done done) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  json doc;
  do {
    doc = body_of(server.call("GET", location));
    if (done(doc)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  } while (std::chrono::steady_clock::now() < until);
  return doc;
}

TEST(RunLeases, ARunIsFollowedAndCancelledThroughAnotherServer) {
  const shared_file file;
  replica a(file, "a");
  replica b(file, "b");
  const api::response started = a.call("POST", "/api/v1/simulations", endless_run());
  ASSERT_EQ(started.status, 202) << started.body;
  const std::string location = header(started, "Location");
  const json seen =
      wait_for(b, location, [](const json& doc) { return doc.value("progress", 0.0) > 0.0; });
  EXPECT_EQ(seen.at("status"), "running");
  EXPECT_GT(seen.at("progress").get<double>(), 0.0) << "b shows the progress of a's lease";

  const api::response cancelled = b.call("DELETE", location);
  ASSERT_EQ(cancelled.status, 200) << cancelled.body;
  EXPECT_EQ(body_of(cancelled).at("status"), "cancelled");
  EXPECT_EQ(body_of(cancelled).at("id"), location.substr(location.rfind('/') + 1));
  EXPECT_EQ(body_of(a.call("GET", location)).at("status"), "cancelled");
  const std::string id = body_of(cancelled).at("id");
  // The run stores its final document, then releases its lease: the DELETE
  // may answer between the two.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (a.db.lease_of(id).has_value() && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_FALSE(a.db.lease_of(id).has_value()) << "the run's end releases its lease";
  EXPECT_EQ(b.call("GET", location + "/trajectory").status, 200);  // what was computed is kept
}

TEST(RunLeases, ARunWhoseLeaseWasEndedElsewhereStoresNothingMore) {
  const shared_file file;
  replica a(file, "a");
  const api::response started = a.call("POST", "/api/v1/simulations", endless_run());
  ASSERT_EQ(started.status, 202) << started.body;
  const std::string id = body_of(started).at("id");
  const auto job = a.service.jobs().find(id);
  ASSERT_NE(job, nullptr);
  // Another server found the lease expired: it stored the run interrupted.
  api::sqlite_store other(file.path());
  other.release_lease(id, "a");
  ASSERT_EQ(other.interrupt_abandoned_runs("simulations", "taken over", "").changed, 1);
  ASSERT_EQ(job->finished.wait_for(std::chrono::seconds(20)), std::future_status::ready)
      << "a's keeper stops the run at its next renewal";
  EXPECT_EQ(job->cause(), api::simulation_jobs::stop_cause::lease_lost);
  const json doc = *other.get("simulations", id);
  EXPECT_EQ(doc.at("status"), "interrupted");
  EXPECT_EQ(doc.at("detail"), "taken over");
}

TEST(RunLeases, StartUpInterruptsOnlyTheRunsNoLiveServerComputes) {
  const shared_file file;
  api::sqlite_store db(file.path());
  const json running = {{"status", "running"}, {"progress", 0.5}};
  const std::string earlier = db.create_run("simulations", running, {"a", 600.0});
  const std::string elsewhere = db.create_run("simulations", running, {"b", 600.0});
  db.renew_leases({"b", 600.0}, {{elsewhere, 0.75}});
  const api::service restarted(db, {}, {"a", 600.0});
  EXPECT_EQ(db.get("simulations", earlier)->at("status"), "interrupted");
  EXPECT_EQ(db.get("simulations", elsewhere)->at("status"), "running");
  EXPECT_EQ(
      body_of(restarted.handle({"GET", "/api/v1/simulations/" + elsewhere, "", ""})).at("progress"),
      0.75);
}

TEST(RunLeases, ADeleteOfARunWhoseServerIsGoneInterruptsIt) {
  const shared_file file;
  replica b(file, "b");
  const std::string id =
      b.db.create_run("simulations", {{"status", "running"}, {"progress", 0.5}}, {"gone", 0.001});
  const api::response r = b.call("DELETE", "/api/v1/simulations/" + id);
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(body_of(r).at("status"), "interrupted");
  EXPECT_EQ(b.call("DELETE", "/api/v1/simulations/" + id).status, 204);
}

TEST(RunLeases, TheKeeperRenewsAQuarterOfALeaseAtMostASecondApart) {
  EXPECT_DOUBLE_EQ(api::lease_keeper::period_seconds(10.0), 1.0);
  EXPECT_DOUBLE_EQ(api::lease_keeper::period_seconds(2.0), 0.5);
  EXPECT_DOUBLE_EQ(api::lease_keeper::period_seconds(0.001), 0.01);
}

}  // namespace
