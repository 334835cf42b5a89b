// The leases of runs in progress (store.hpp, "Runs"), on both engines: who
// computes a run, its progress, a cancellation asked through any server,
// and which runs start-up and the lease keeper store "interrupted".
#include <chrono>
#include <string>
#include <thread>

#include "store_engine_fixture.hpp"

namespace {

using formation::api::store;
using nlohmann::json;

class StoreLeases : public formation::testing::StoreEngine {
 protected:
  // Long enough never to expire during a test, however slow the build.
  const store::lease server_a{"server-a", 600.0};
  const store::lease server_b{"server-b", 600.0};
  const json running = {{"status", "running"}, {"progress", 0.0}};

  // A lease of one millisecond, expired once this returns.
  std::string expired_run(const std::string& owner) {
    const std::string id = db_->create_run("simulations", running, {owner, 0.001});
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return id;
  }
};

TEST_P(StoreLeases, ARunIsStoredWithTheLeaseOfItsServer) {
  const std::string id = db_->create_run("simulations", running, server_a);
  EXPECT_EQ(db_->get("simulations", id), running);
  const auto lease = db_->lease_of(id);
  ASSERT_TRUE(lease.has_value());
  EXPECT_EQ(lease->owner, "server-a");
  EXPECT_EQ(lease->progress, 0.0);
  EXPECT_FALSE(lease->cancel_requested);
  EXPECT_FALSE(lease->expired);
  EXPECT_FALSE(db_->lease_of("si_none").has_value());
}

TEST_P(StoreLeases, RenewalsCarryProgressAndCancellationToEveryServer) {
  const std::string id = db_->create_run("simulations", running, server_a);
  const auto other = database_->open();  // a second server on the same database
  EXPECT_TRUE(db_->renew_leases(server_a, {{id, 0.25}}).cancel_requested.empty());
  EXPECT_EQ(other->lease_of(id)->progress, 0.25);
  EXPECT_TRUE(other->request_cancel(id));
  const store::renewal renewed = db_->renew_leases(server_a, {{id, 0.5}});
  EXPECT_EQ(renewed.cancel_requested, std::vector<std::string>{id});
  EXPECT_TRUE(renewed.lost.empty());
  EXPECT_TRUE(other->lease_of(id)->cancel_requested);
  EXPECT_EQ(other->lease_of(id)->progress, 0.5);
}

TEST_P(StoreLeases, OnlyTheHolderRenewsOrReleasesALease) {
  const std::string id = db_->create_run("simulations", running, server_a);
  EXPECT_EQ(db_->renew_leases(server_b, {{id, 0.9}}).lost, std::vector<std::string>{id});
  db_->release_lease(id, "server-b");
  EXPECT_EQ(db_->lease_of(id)->progress, 0.0);
  db_->release_lease(id, "server-a");
  EXPECT_FALSE(db_->lease_of(id).has_value());
  EXPECT_FALSE(db_->request_cancel(id));
  EXPECT_EQ(db_->renew_leases(server_a, {{id, 1.0}}).lost, std::vector<std::string>{id});
}

TEST_P(StoreLeases, AnExpiredLeaseIsRenewedByItsHolderUntilAnotherServerEndsIt) {
  const std::string id = expired_run("server-a");
  EXPECT_TRUE(db_->lease_of(id)->expired);
  EXPECT_TRUE(db_->renew_leases(server_a, {{id, 0.1}}).lost.empty());
  EXPECT_FALSE(db_->lease_of(id)->expired);
}

TEST_P(StoreLeases, RunsNoServerComputesAreInterruptedAndTheOthersSpared) {
  const std::string unleased = db_->create("simulations", {{"status", "running"}, {"n", 1}});
  const std::string expired = expired_run("server-c");
  const std::string restarting = db_->create_run("simulations", running, server_b);
  const std::string live = db_->create_run("simulations", running, server_a);
  const std::string finished = db_->create("simulations", {{"status", "completed"}});
  const store::status_change changed =
      db_->interrupt_abandoned_runs("simulations", "the server stopped", "server-b");
  EXPECT_EQ(changed.changed, 3);
  EXPECT_TRUE(changed.unreadable.empty());
  EXPECT_EQ(db_->get("simulations", unleased),
            json({{"status", "interrupted"}, {"n", 1}, {"detail", "the server stopped"}}));
  for (const std::string& id : {expired, restarting}) {
    EXPECT_EQ((*db_->get("simulations", id))["status"], "interrupted") << id;
    EXPECT_FALSE(db_->lease_of(id).has_value()) << id;
  }
  EXPECT_EQ(db_->get("simulations", live), running);
  EXPECT_TRUE(db_->lease_of(live).has_value());
  EXPECT_EQ(db_->get("simulations", finished), json({{"status", "completed"}}));
  EXPECT_EQ(db_->interrupt_abandoned_runs("simulations", "", "").changed, 0);
  // The holder of the lost lease finds it gone at its next renewal.
  EXPECT_EQ(db_->renew_leases({"server-c", 600.0}, {{expired, 0.5}}).lost,
            std::vector<std::string>{expired});
}

TEST_P(StoreLeases, OnlyRunsOfTheKindAreInterrupted) {
  const std::string sweep = db_->create("sweeps", running);
  EXPECT_EQ(db_->interrupt_abandoned_runs("simulations", "stopped", "").changed, 0);
  EXPECT_EQ(db_->get("sweeps", sweep), running);
}

TEST_P(StoreLeases, ALeaseGoesWithItsDocument) {
  const std::string id = db_->create_run("simulations", running, server_a);
  EXPECT_TRUE(db_->remove("simulations", id));
  EXPECT_FALSE(db_->lease_of(id).has_value());
}

TEST_P(StoreLeases, ALeaseSurvivesReopening) {
  const std::string id = db_->create_run("simulations", running, server_a);
  db_->sync();
  db_.reset();
  db_ = database_->open();
  EXPECT_EQ(db_->lease_of(id)->owner, "server-a");
}

INSTANTIATE_TEST_SUITE_P(Engines, StoreLeases, formation::testing::store_engines,
                         formation::testing::engine_name);

}  // namespace
