// The SQLite engine's own behaviour (what both engines do alike:
// store_engines_test.cpp): a removal and a run's final write are all or
// nothing, a write synced later is read at once by another connection, and a
// refused file is closed again.
#include "formation/api/sqlite_store.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <iterator>
#include <string>

namespace {

using formation::api::sqlite_store;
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

TEST(SqliteStore, ARemovalThatFailsHalfwayRemovesNothing) {
  const auto path = temp_database();
  sqlite_store db(path.string());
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
TEST(SqliteStore, TheLastChunkAndTheFinalDocumentGoTogether) {
  const auto path = temp_database();
  sqlite_store db(path.string());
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
TEST(SqliteStore, ADocumentSyncedLaterIsReadAtOnceAndSurvivesReopening) {
  const auto path = temp_database();
  std::string id;
  {
    sqlite_store db(path.string());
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
  sqlite_store reopened(path.string());
  EXPECT_EQ(reopened.get("simulations", id), json({{"status", "completed"}}));
  std::filesystem::remove_all(path.parent_path());
}

std::size_t open_descriptors() {
  const std::filesystem::directory_iterator fds("/proc/self/fd");
  return static_cast<std::size_t>(std::distance(begin(fds), end(fds)));
}

TEST(SqliteStore, ANewerSchemaIsRefusedAndItsFileClosed) {
  const auto path = temp_database();
  { sqlite_store db(path.string()); }
  execute_directly(path, "PRAGMA user_version = 99;");
  const std::size_t before = open_descriptors();
  try {
    sqlite_store refused(path.string());
    ADD_FAILURE() << "a database of schema 99 was opened";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("newer than this server"), std::string::npos) << e.what();
  }
  EXPECT_EQ(open_descriptors(), before);  // the database, its WAL and its shared memory
  std::filesystem::remove_all(path.parent_path());
}

}  // namespace
