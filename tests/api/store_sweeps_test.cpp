// The queue of sweep runs (store.hpp, "Sweeps"), on both engines: claims by
// servers sharing the database never overlap, an expired claim is claimed
// again, only the latest attempt records a result, and results read back
// by index.
#include <algorithm>
#include <chrono>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "store_engine_fixture.hpp"

namespace {

using formation::api::store;
using nlohmann::json;

class StoreSweeps : public formation::testing::StoreEngine {
 protected:
  const store::lease server_a{"server-a", 600.0};
  const store::lease server_b{"server-b", 600.0};
  const json sweep = {{"status", "running"}, {"runs", 3}};
  const json summary = {{"runs", 3}};
};

TEST_P(StoreSweeps, ServersClaimDifferentRunsInIndexOrder) {
  const std::string id = db_->create_sweep(sweep, summary, 3);
  const auto other = database_->open();
  const auto first = db_->claim_sweep_run(server_a);
  const auto second = other->claim_sweep_run(server_b);
  const auto third = db_->claim_sweep_run(server_a);
  ASSERT_TRUE(first && second && third);
  EXPECT_EQ(first->sweep_id, id);
  EXPECT_EQ(std::vector<std::int64_t>({first->index, second->index, third->index}),
            std::vector<std::int64_t>({0, 1, 2}));
  EXPECT_EQ(first->attempt, 1);
  EXPECT_FALSE(other->claim_sweep_run(server_b).has_value());
  const store::sweep_counts counts = db_->count_sweep_runs(id);
  EXPECT_EQ(counts.queued, 0);
  EXPECT_EQ(counts.claimed, 3);
}

TEST_P(StoreSweeps, TheOldestSweepIsServedFirst) {
  const std::string older = db_->create_sweep(sweep, summary, 1);
  const std::string newer = db_->create_sweep(sweep, summary, 1);
  EXPECT_EQ(db_->claim_sweep_run(server_a)->sweep_id, older);
  EXPECT_EQ(db_->claim_sweep_run(server_a)->sweep_id, newer);
}

TEST_P(StoreSweeps, OnlyTheLatestAttemptRecordsAResult) {
  const std::string id = db_->create_sweep(sweep, summary, 1);
  const auto lost = db_->claim_sweep_run({"server-a", 0.001});
  ASSERT_TRUE(lost.has_value());
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const auto again = db_->claim_sweep_run(server_b);  // the claim expired
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->index, lost->index);
  EXPECT_EQ(again->attempt, 2);
  EXPECT_FALSE(db_->complete_sweep_run(*lost, "server-a", {{"by", "a"}}));
  EXPECT_FALSE(db_->complete_sweep_run(*again, "server-a", {{"by", "a"}}));  // not a's claim
  EXPECT_TRUE(db_->complete_sweep_run(*again, "server-b", {{"by", "b"}}));
  EXPECT_FALSE(db_->complete_sweep_run(*again, "server-b", {{"by", "b twice"}}));
  const auto results = db_->sweep_results(id, -1, 10);
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].second, json({{"by", "b"}}));
  EXPECT_EQ(db_->count_sweep_runs(id).done, 1);
  EXPECT_FALSE(db_->claim_sweep_run(server_a).has_value());
}

TEST_P(StoreSweeps, ARenewedClaimIsNotTakenOver) {
  db_->create_sweep(sweep, summary, 1);
  const store::lease short_lease{"server-a", 0.2};
  const auto claim = db_->claim_sweep_run(short_lease);
  ASSERT_TRUE(claim.has_value());
  db_->renew_sweep_runs(server_a, {*claim});  // now 600 s
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_FALSE(db_->claim_sweep_run(server_b).has_value());
  EXPECT_TRUE(db_->complete_sweep_run(*claim, "server-a", {{"ok", true}}));
}

TEST_P(StoreSweeps, ResultsReadBackByIndexInPages) {
  const std::string id = db_->create_sweep(sweep, summary, 5);
  std::vector<store::sweep_claim> claims;
  while (auto c = db_->claim_sweep_run(server_a)) claims.push_back(*c);
  ASSERT_EQ(claims.size(), 5u);
  std::reverse(claims.begin(), claims.end());  // recorded last to first
  for (const auto& c : claims) {
    ASSERT_TRUE(db_->complete_sweep_run(c, "server-a", {{"index", c.index}}));
  }
  const auto first = db_->sweep_results(id, -1, 2);
  const auto rest = db_->sweep_results(id, first.back().first, 10);
  std::vector<std::int64_t> seen;
  for (const auto& page : {first, rest}) {
    for (const auto& [index, result] : page) {
      EXPECT_EQ(result, json({{"index", index}}));
      seen.push_back(index);
    }
  }
  EXPECT_EQ(seen, std::vector<std::int64_t>({0, 1, 2, 3, 4}));
}

TEST_P(StoreSweeps, CancellingLeavesClaimedRunsToFinish) {
  const std::string id = db_->create_sweep(sweep, summary, 3);
  const auto claim = db_->claim_sweep_run(server_a);
  EXPECT_EQ(db_->cancel_sweep_runs(id), 2);
  EXPECT_FALSE(db_->claim_sweep_run(server_b).has_value());
  EXPECT_TRUE(db_->complete_sweep_run(*claim, "server-a", {{"ok", true}}));
  const store::sweep_counts counts = db_->count_sweep_runs(id);
  EXPECT_EQ(counts.cancelled, 2);
  EXPECT_EQ(counts.done, 1);
}

TEST_P(StoreSweeps, ASweepGoesWithItsRuns) {
  const std::string id = db_->create_sweep(sweep, summary, 3);
  const auto claim = db_->claim_sweep_run(server_a);
  EXPECT_EQ(db_->get("sweeps", id), sweep);
  EXPECT_EQ(db_->list("sweeps", 10).items.at(0).second, summary);
  EXPECT_TRUE(db_->remove("sweeps", id));
  EXPECT_EQ(db_->count_sweep_runs(id).queued, 0);
  EXPECT_FALSE(db_->complete_sweep_run(*claim, "server-a", {{"late", true}}));
  EXPECT_FALSE(db_->claim_sweep_run(server_b).has_value());
}

TEST_P(StoreSweeps, ConcurrentClaimsNeverShareARun) {
  const std::string id = db_->create_sweep(sweep, summary, 60);
  std::vector<std::vector<std::int64_t>> claimed(3);
  std::vector<std::thread> servers;
  for (int s = 0; s < 3; ++s) {
    servers.emplace_back([&, s] {
      const auto db = database_->open();
      const store::lease holder{"server-" + std::to_string(s), 600.0};
      while (const auto c = db->claim_sweep_run(holder)) {
        claimed[static_cast<std::size_t>(s)].push_back(c->index);
        EXPECT_TRUE(db->complete_sweep_run(*c, holder.owner, {{"by", s}}));
      }
    });
  }
  for (std::thread& t : servers) t.join();
  std::multiset<std::int64_t> all;
  for (const auto& list : claimed) all.insert(list.begin(), list.end());
  EXPECT_EQ(all.size(), 60u);
  EXPECT_EQ(std::set<std::int64_t>(all.begin(), all.end()).size(), 60u);
  EXPECT_EQ(db_->count_sweep_runs(id).done, 60);
}

TEST_P(StoreSweeps, AQueuedSweepIsAnnouncedWhereTheEngineCan) {
  if (!db_->announces_sweeps()) {
    EXPECT_EQ(GetParam(), "sqlite");
    EXPECT_FALSE(db_->wait_for_queued_sweeps(0.01));
    return;
  }
  EXPECT_FALSE(db_->wait_for_queued_sweeps(0.05));  // listening from now on; nothing queued yet
  const auto other = database_->open();
  other->create_sweep(sweep, summary, 1);
  EXPECT_TRUE(db_->wait_for_queued_sweeps(30.0));
  EXPECT_FALSE(db_->wait_for_queued_sweeps(0.05));  // heard once
}

INSTANTIATE_TEST_SUITE_P(Engines, StoreSweeps, formation::testing::store_engines,
                         formation::testing::engine_name);

}  // namespace
