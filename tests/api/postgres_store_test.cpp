// The PostgreSQL engine's own behaviour, on a database of the test's own:
// servers starting together migrate the schema once, a newer schema is
// refused, a connection the server dropped is opened again, a removal
// that fails halfway removes nothing, and a write that waits for the next
// sync is visible at once.
#include "formation/api/postgres_store.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <string>
#include <thread>
#include <vector>

#include "postgres_test_database.hpp"

namespace {

using formation::api::postgres_store;
using formation::api::store;
using formation::testing::postgres_test_database;
using nlohmann::json;

TEST(PostgresStore, ServersStartingTogetherMigrateOnce) {
  const postgres_test_database db;
  constexpr int servers = 6;
  std::atomic<int> opened{0};
  std::vector<std::string> errors(servers);
  std::vector<std::thread> threads;
  for (int i = 0; i < servers; ++i) {
    threads.emplace_back([&, i] {
      try {
        postgres_store s(db.url());
        (void)s.create("transforms", {{"server", i}});
        ++opened;
      } catch (const std::exception& e) {
        errors[static_cast<std::size_t>(i)] = e.what();
      }
    });
  }
  for (std::thread& t : threads) t.join();
  for (const std::string& e : errors) EXPECT_EQ(e, "");
  EXPECT_EQ(opened.load(), servers);
  EXPECT_EQ(db.execute("SELECT count(*) FROM formation_schema"), "1");
  EXPECT_EQ(db.execute("SELECT version FROM formation_schema"),
            std::to_string(store::schema_version));
  EXPECT_EQ(db.execute("SELECT count(*) FROM resources"), std::to_string(servers));
}

TEST(PostgresStore, ANewerSchemaIsRefused) {
  const postgres_test_database db;
  { const postgres_store s(db.url()); }
  db.execute("UPDATE formation_schema SET version = 99");
  try {
    const postgres_store refused(db.url());
    ADD_FAILURE() << "a database of schema 99 was opened";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("newer than this server"), std::string::npos) << e.what();
  }
}

TEST(PostgresStore, AnUnreachableDatabaseIsAnErrorThatSaysSo) {
  try {
    const postgres_store s("postgresql://postgres@127.0.0.1:1/none?connect_timeout=2");
    ADD_FAILURE() << "connected to port 1";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot connect to the database"), std::string::npos)
        << e.what();
  }
}

// The server ends the store's session (as a restart or an administrator
// would): the next call opens a new one and works.
TEST(PostgresStore, ADroppedConnectionIsOpenedAgain) {
  const postgres_test_database db;
  postgres_store s(db.url());
  const std::string id = s.create("transforms", {{"n", 3}});
  const std::string ended = db.execute(
      "SELECT count(pg_terminate_backend(pid)) FROM pg_stat_activity "
      "WHERE datname = current_database() AND pid <> pg_backend_pid()");
  EXPECT_EQ(ended, "1");
  EXPECT_EQ(s.get("transforms", id), json({{"n", 3}}));
  EXPECT_EQ(s.probe_write(), std::nullopt);
}

TEST(PostgresStore, ARemovalThatFailsHalfwayRemovesNothing) {
  const postgres_test_database db;
  postgres_store s(db.url());
  const std::string id = s.create("simulations", {{"n", 6}});
  s.put_trajectory_chunk(id, 0, {"0.0", "[[1.0,2.0]]", "[[0.0,0.0]]", "", "0.5", "null"});
  db.execute(
      "CREATE FUNCTION refuse() RETURNS trigger LANGUAGE plpgsql AS "
      "$$ BEGIN RAISE EXCEPTION 'refused by the test'; END $$;"
      "CREATE TRIGGER refuse BEFORE DELETE ON trajectory_chunks "
      "FOR EACH ROW EXECUTE FUNCTION refuse()");
  EXPECT_THROW((void)s.remove("simulations", id), std::runtime_error);
  EXPECT_EQ(s.get("simulations", id), json({{"n", 6}}));
  EXPECT_TRUE(s.trajectory_chunk_at(id, 0).has_value());
  db.execute("DROP TRIGGER refuse ON trajectory_chunks");
  EXPECT_TRUE(s.remove("simulations", id));  // the store is usable after the rollback
  EXPECT_FALSE(s.get("simulations", id).has_value());
}

TEST(PostgresStore, ADocumentSyncedLaterIsCommittedAtOnce) {
  const postgres_test_database db;
  postgres_store s(db.url());
  const std::string id = s.create("simulations", {{"status", "running"}}, std::nullopt,
                                  store::durability::with_next_sync);
  EXPECT_EQ(db.execute("SELECT body FROM resources WHERE id = '" + id + "'"),
            R"({"status":"running"})");
  s.sync();
  EXPECT_EQ(db.execute("SELECT at FROM write_probe WHERE id = 1"), "1");
}

// Ids come from the server's URL paths: one with a NUL byte names nothing,
// and is refused before it reaches libpq (which would cut it short).
TEST(PostgresStore, AnIdWithANulByteIsRefused) {
  const postgres_test_database db;
  postgres_store s(db.url());
  const std::string id = s.create("transforms", {{"n", 3}});
  EXPECT_THROW((void)s.get("transforms", id + std::string(1, '\0') + "x"), std::invalid_argument);
  EXPECT_EQ(s.get("transforms", id), json({{"n", 3}}));
}

}  // namespace
