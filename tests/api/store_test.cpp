// The SQLite store: documents survive reopening the file, ids are distinct,
// lists are ordered, paginated and read from the summaries; a removal and a
// run's final write are all or nothing, and a refused file is closed again.
#include "formation/api/store.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <iterator>
#include <set>
#include <string>

namespace {

using formation::api::store;
using nlohmann::json;

std::filesystem::path temp_database() {
  const auto dir =
      std::filesystem::temp_directory_path() /
      ("formation-store-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
       "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir / "formation.sqlite";
}

TEST(Store, DocumentsSurviveReopening) {
  const auto path = temp_database();
  std::string id;
  {
    store db(path.string());
    id = db.create("simulations", {{"n", 6}});
    db.put_trajectory_chunk(id, 0, {"0.0", "[[1.0,2.0]]", "[[0.0,0.0]]", "", "0.5", "null"});
  }
  store reopened(path.string());
  EXPECT_EQ(reopened.get("simulations", id), json({{"n", 6}}));
  ASSERT_TRUE(reopened.trajectory_chunk_at(id, 0).has_value());
  EXPECT_EQ(reopened.trajectory_chunk_at(id, 0)->z, "[[1.0,2.0]]");
  EXPECT_EQ(reopened.trajectory_column_at(id, 0, "error"), "0.5");
  EXPECT_THROW((void)reopened.trajectory_column_at(id, 0, "body"), std::invalid_argument);
  EXPECT_FALSE(reopened.get("stabilizers", id).has_value());  // kinds are separate
  EXPECT_TRUE(reopened.remove("simulations", id));
  EXPECT_FALSE(reopened.trajectory_chunk_at(id, 0).has_value());
  std::filesystem::remove_all(path.parent_path());
}

// Runs `sql` on the file through a connection of the test's own.
void execute_directly(const std::filesystem::path& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.string().c_str(), &db), SQLITE_OK);
  char* error = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error), SQLITE_OK)
      << (error ? error : "");
  sqlite3_free(error);
  sqlite3_close(db);
}

TEST(Store, ARemovalThatFailsHalfwayRemovesNothing) {
  const auto path = temp_database();
  store db(path.string());
  const std::string id = db.create("simulations", {{"n", 6}});
  db.put_trajectory_chunk(id, 0, {"0.0", "[[1.0,2.0]]", "[[0.0,0.0]]", "", "0.5", "null"});
  // The second statement of the removal, on the trajectory, fails.
  execute_directly(path,
                   "CREATE TRIGGER refuse BEFORE DELETE ON trajectory_chunks "
                   "BEGIN SELECT RAISE(ABORT, 'refused by the test'); END;");
  EXPECT_THROW((void)db.remove("simulations", id), std::runtime_error);
  EXPECT_EQ(db.get("simulations", id), json({{"n", 6}}));
  EXPECT_TRUE(db.trajectory_chunk_at(id, 0).has_value());
  execute_directly(path, "DROP TRIGGER refuse;");
  EXPECT_TRUE(db.remove("simulations", id));  // the store is usable after the rollback
  EXPECT_FALSE(db.get("simulations", id).has_value());
  std::filesystem::remove_all(path.parent_path());
}

// The last chunk and the final document are one commit: when the document's
// update fails, the chunk is not there either; when the chunk would pass
// the limit, neither is written.
TEST(Store, TheLastChunkAndTheFinalDocumentGoTogether) {
  const auto path = temp_database();
  store db(path.string());
  const std::string id = db.create("simulations", {{"status", "running"}});
  const formation::api::trajectory_chunk chunk{"0.0", "[[1.0,2.0]]", "[[0.0,0.0]]",
                                               "",    "0.5",         "null"};
  execute_directly(path,
                   "CREATE TRIGGER refuse BEFORE UPDATE ON resources "
                   "BEGIN SELECT RAISE(ABORT, 'refused by the test'); END;");
  EXPECT_THROW(db.replace_with_last_chunk("simulations", id, {{"status", "completed"}}, 0, chunk),
               std::runtime_error);
  EXPECT_EQ(db.get("simulations", id), json({{"status", "running"}}));
  EXPECT_FALSE(db.trajectory_chunk_at(id, 0).has_value());
  execute_directly(path, "DROP TRIGGER refuse;");
  db.replace_with_last_chunk("simulations", id, {{"status", "completed"}}, 0, chunk);
  EXPECT_EQ(db.get("simulations", id), json({{"status", "completed"}}));
  ASSERT_TRUE(db.trajectory_chunk_at(id, 0).has_value());

  db.set_max_bytes(db.used_bytes() + 10);
  const formation::api::trajectory_chunk big{"0.0", std::string(100000, '1'), "", "", "", ""};
  EXPECT_THROW(db.replace_with_last_chunk("simulations", id, {{"status", "failed"}}, 1, big),
               formation::api::store_full);
  EXPECT_EQ(db.get("simulations", id), json({{"status", "completed"}}));
  EXPECT_FALSE(db.trajectory_chunk_at(id, 1).has_value());
  std::filesystem::remove_all(path.parent_path());
}

// A document written to be synced later is stored like any other: another
// connection reads it at once, it survives reopening, and the store's
// later commits are as durable as before (the next one syncs it).
TEST(Store, ADocumentSyncedLaterIsReadAtOnceAndSurvivesReopening) {
  const auto path = temp_database();
  std::string id;
  {
    store db(path.string());
    id = db.create("simulations", {{"status", "running"}}, std::nullopt,
                   store::durability::with_next_sync);
    sqlite3* other = nullptr;
    ASSERT_EQ(sqlite3_open(path.string().c_str(), &other), SQLITE_OK);
    sqlite3_stmt* select = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(other, "SELECT count(*) FROM resources WHERE id = ?", -1, &select,
                                 nullptr),
              SQLITE_OK);
    sqlite3_bind_text(select, 1, id.c_str(), -1, SQLITE_TRANSIENT);
    ASSERT_EQ(sqlite3_step(select), SQLITE_ROW);
    EXPECT_EQ(sqlite3_column_int(select, 0), 1);
    sqlite3_finalize(select);
    sqlite3_close(other);
    db.sync();
    db.replace("simulations", id, {{"status", "completed"}});
  }
  store reopened(path.string());
  EXPECT_EQ(reopened.get("simulations", id), json({{"status", "completed"}}));
  std::filesystem::remove_all(path.parent_path());
}

std::size_t open_descriptors() {
  const std::filesystem::directory_iterator fds("/proc/self/fd");
  return static_cast<std::size_t>(std::distance(begin(fds), end(fds)));
}

TEST(Store, ANewerSchemaIsRefusedAndItsFileClosed) {
  const auto path = temp_database();
  { store db(path.string()); }
  execute_directly(path, "PRAGMA user_version = 99;");
  const std::size_t before = open_descriptors();
  try {
    store refused(path.string());
    ADD_FAILURE() << "a database of schema 99 was opened";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("newer than this server"), std::string::npos) << e.what();
  }
  EXPECT_EQ(open_descriptors(), before);  // the database, its WAL and its shared memory
  std::filesystem::remove_all(path.parent_path());
}

TEST(Store, IdsAreDistinctAndSayTheirKind) {
  store db(":memory:");
  std::set<std::string> ids;
  for (int i = 0; i < 500; ++i) ids.insert(db.create("transforms", {{"i", i}}));
  EXPECT_EQ(ids.size(), 500u);
  EXPECT_TRUE(ids.begin()->starts_with("tr_"));
}

TEST(Store, ListPagesInCreationOrder) {
  store db(":memory:");
  std::vector<std::string> ids;
  for (int i = 0; i < 5; ++i) {
    ids.push_back(
        db.create("formations", {{"i", i}, {"big", std::string(1000, 'x')}}, json{{"i", i}}));
  }
  (void)db.create("formations", {{"unlisted", true}});  // no summary: not listed
  (void)db.create("transforms", {{"other", true}}, json{{"other", true}});
  const store::page a = db.list("formations", 3);
  ASSERT_EQ(a.items.size(), 3u);
  EXPECT_EQ(a.items[2].first, ids[2]);
  ASSERT_TRUE(a.next.has_value());
  const store::page b = db.list("formations", 3, *a.next);
  ASSERT_EQ(b.items.size(), 2u);
  EXPECT_EQ(b.items[1].second, json({{"i", 4}}));
  EXPECT_FALSE(b.next.has_value());
}

}  // namespace
