// What every store engine does alike, run on both: SQLite (a file of the
// test's own) and PostgreSQL (a database of the test's own on the fixture's
// cluster). Two stores opened on one database stand for two servers sharing
// it: what one writes, the other reads and removes.
#include <set>
#include <string>

#include "store_engine_fixture.hpp"

namespace {

using formation::api::store;
using formation::api::trajectory_chunk;
using formation::testing::StoreEngine;
using nlohmann::json;

const trajectory_chunk one_sample{"0.0", "[[1.0,2.0]]", "[[0.0,0.0]]", "", "0.5", "null"};

TEST_P(StoreEngine, DocumentsAreStoredReadReplacedAndRemoved) {
  const std::string id = db_->create("simulations", {{"n", 6}, {"status", "running"}});
  EXPECT_EQ(db_->get("simulations", id), json({{"n", 6}, {"status", "running"}}));
  EXPECT_FALSE(db_->get("stabilizers", id).has_value());  // kinds are separate
  db_->replace("simulations", id, {{"n", 7}});
  EXPECT_EQ(db_->get_text("simulations", id), R"({"n":7})");
  db_->put_trajectory_chunk(id, 0, one_sample);
  EXPECT_TRUE(db_->remove("simulations", id));
  EXPECT_FALSE(db_->get("simulations", id).has_value());
  EXPECT_FALSE(db_->trajectory_chunk_at(id, 0).has_value());  // removed with its document
  EXPECT_FALSE(db_->remove("simulations", id));
}

// JSON writes a NUL character as \u0000: both engines keep it as text.
TEST_P(StoreEngine, TextWithANulCharacterRoundTrips) {
  const json body = {{"name", std::string("a\0b", 3)}, {"unicode", "ξ → z"}};
  const std::string id = db_->create("formations", body, json{{"name", std::string("a\0b", 3)}});
  EXPECT_EQ(db_->get("formations", id), body);
  ASSERT_EQ(db_->list("formations", 10).items.size(), 1u);
  EXPECT_EQ(db_->list("formations", 10).items[0].second["name"], std::string("a\0b", 3));
}

TEST_P(StoreEngine, TrajectoryChunksAndColumnsReadBack) {
  const std::string id = db_->create("simulations", {{"n", 1}});
  db_->put_trajectory_chunk(id, 0, one_sample);
  db_->put_trajectory_chunk(id, 1, {"0.1", "[[1.5,2.5]]", "[[0.5,0.5]]", "", "0.25", "3"});
  db_->put_trajectory_chunk(id, 1, {"0.1", "[[1.6,2.6]]", "[[0.6,0.6]]", "", "0.2", "3"});
  ASSERT_TRUE(db_->trajectory_chunk_at(id, 1).has_value());
  EXPECT_EQ(db_->trajectory_chunk_at(id, 1)->z, "[[1.6,2.6]]");  // written again: replaced
  EXPECT_EQ(db_->trajectory_column_at(id, 0, "error"), "0.5");
  EXPECT_EQ(db_->trajectory_column_at(id, 1, "min_distance"), "3");
  EXPECT_FALSE(db_->trajectory_chunk_at(id, 2).has_value());
  EXPECT_THROW((void)db_->trajectory_column_at(id, 0, "body"), std::invalid_argument);
  db_->remove_trajectory(id);
  EXPECT_FALSE(db_->trajectory_chunk_at(id, 0).has_value());
  EXPECT_TRUE(db_->get("simulations", id).has_value());
}

TEST_P(StoreEngine, IdsAreDistinctAndSayTheirKind) {
  std::set<std::string> ids;
  for (int i = 0; i < 200; ++i) ids.insert(db_->create("transforms", {{"i", i}}));
  EXPECT_EQ(ids.size(), 200u);
  EXPECT_TRUE(ids.begin()->starts_with("tr_"));
  EXPECT_EQ(db_->ids("transforms", 500).size(), 200u);
  EXPECT_EQ(db_->ids("transforms", 3).size(), 3u);
}

TEST_P(StoreEngine, ListPagesInCreationOrderFromSummaries) {
  std::vector<std::string> ids;
  for (int i = 0; i < 5; ++i) {
    ids.push_back(
        db_->create("formations", {{"i", i}, {"big", std::string(1000, 'x')}}, json{{"i", i}}));
  }
  (void)db_->create("formations", {{"unlisted", true}});  // no summary: not listed
  (void)db_->create("transforms", {{"other", true}}, json{{"other", true}});
  const store::page a = db_->list("formations", 3);
  ASSERT_EQ(a.items.size(), 3u);
  EXPECT_EQ(a.items[0].first, ids[0]);
  EXPECT_EQ(a.items[2].first, ids[2]);
  ASSERT_TRUE(a.next.has_value());
  const store::page b = db_->list("formations", 3, *a.next);
  ASSERT_EQ(b.items.size(), 2u);
  EXPECT_EQ(b.items[0].first, ids[3]);
  EXPECT_EQ(b.items[1].second, json({{"i", 4}}));
  EXPECT_FALSE(b.next.has_value());
}

TEST_P(StoreEngine, SummariesAreFilledAndDocumentsUpgraded) {
  const std::string id = db_->create("transforms", {{"n", 3}});
  EXPECT_TRUE(db_->list("transforms", 10).items.empty());
  const auto unreadable = db_->fill_summaries("transforms", [](const json& doc) {
    return json{{"n", doc["n"]}};
  });
  EXPECT_TRUE(unreadable.empty());
  ASSERT_EQ(db_->list("transforms", 10).items.size(), 1u);
  EXPECT_EQ(db_->list("transforms", 10).items[0].second, json({{"n", 3}}));
  (void)db_->upgrade_documents("transforms", [](const json& doc) -> std::optional<json> {
    json out = doc;
    out["version"] = 2;
    return out;
  });
  EXPECT_EQ(db_->get("transforms", id), json({{"n", 3}, {"version", 2}}));
}

TEST_P(StoreEngine, TheLastChunkAndTheFinalDocumentAreOneWrite) {
  const std::string id = db_->create("simulations", {{"status", "running"}});
  db_->replace_with_last_chunk("simulations", id, {{"status", "completed"}}, 0, one_sample);
  EXPECT_EQ(db_->get("simulations", id), json({{"status", "completed"}}));
  EXPECT_TRUE(db_->trajectory_chunk_at(id, 0).has_value());
}

// Past the limit writes are refused and nothing is written; a status change
// of an existing document is not refused.
TEST_P(StoreEngine, AFullStoreRefusesNewWrites) {
  const std::string id = db_->create("simulations", {{"status", "running"}});
  db_->set_max_bytes(db_->used_bytes() + 10);
  const trajectory_chunk big{"0.0", std::string(100000, '1'), "", "", "", ""};
  EXPECT_THROW(db_->put_trajectory_chunk(id, 0, big), formation::api::store_full);
  EXPECT_THROW((void)db_->create("formations", {{"big", std::string(100000, 'x')}}),
               formation::api::store_full);
  EXPECT_THROW(db_->replace_with_last_chunk("simulations", id, {{"status", "failed"}}, 0, big),
               formation::api::store_full);
  EXPECT_EQ(db_->get("simulations", id), json({{"status", "running"}}));
  EXPECT_FALSE(db_->trajectory_chunk_at(id, 0).has_value());
  db_->replace("simulations", id, {{"status", "completed"}});
  EXPECT_EQ(db_->get("simulations", id), json({{"status", "completed"}}));
  db_->set_max_bytes(0);
  EXPECT_NO_THROW(db_->put_trajectory_chunk(id, 0, big));
}

TEST_P(StoreEngine, TheWriteProbeCommits) {
  EXPECT_EQ(db_->probe_write(), std::nullopt);
  EXPECT_EQ(db_->probe_write(), std::nullopt);
}

// Two servers on one database: each reads, lists and removes what the
// other wrote, a document written to be synced later among them.
TEST_P(StoreEngine, TwoStoresOnOneDatabaseShareEverything) {
  const std::unique_ptr<store> other = database_->open();
  const std::string a = db_->create("transforms", {{"n", 1}}, json{{"n", 1}});
  const std::string b = other->create("transforms", {{"n", 2}}, json{{"n", 2}});
  const std::string running = db_->create("simulations", {{"status", "running"}}, std::nullopt,
                                          store::durability::with_next_sync);
  EXPECT_EQ(other->get("transforms", a), json({{"n", 1}}));
  EXPECT_EQ(db_->get("transforms", b), json({{"n", 2}}));
  EXPECT_EQ(other->get("simulations", running), json({{"status", "running"}}));
  db_->sync();
  other->put_trajectory_chunk(running, 0, one_sample);
  EXPECT_EQ(db_->trajectory_column_at(running, 0, "t"), "0.0");
  const store::page listed = other->list("transforms", 10);
  ASSERT_EQ(listed.items.size(), 2u);
  EXPECT_EQ(listed.items[0].first, a);
  EXPECT_TRUE(other->remove("transforms", a));
  EXPECT_FALSE(db_->get("transforms", a).has_value());
}

// Reopened (a server restarted), the store finds what it held.
TEST_P(StoreEngine, DocumentsSurviveReopening) {
  const std::string id = db_->create("simulations", {{"n", 6}});
  db_->put_trajectory_chunk(id, 0, one_sample);
  db_.reset();
  db_ = database_->open();
  EXPECT_EQ(db_->get("simulations", id), json({{"n", 6}}));
  EXPECT_EQ(db_->trajectory_column_at(id, 0, "z"), "[[1.0,2.0]]");
}

INSTANTIATE_TEST_SUITE_P(Engines, StoreEngine, formation::testing::store_engines,
                         formation::testing::engine_name);

}  // namespace
