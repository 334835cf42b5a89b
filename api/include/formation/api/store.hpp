#pragma once
// Persistence of the API's resources in SQLite (WAL, synchronous=FULL): each
// resource is a JSON document under a kind ("transforms", "stabilizers", …)
// and a server-made id. A write returns only after its commit. One
// connection, serialized by a mutex: safe from any number of threads.
#include <cstdint>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

struct sqlite3;

namespace formation::api {

class store {
 public:
  // Opens (creating or migrating) the database file; ":memory:" for tests.
  explicit store(const std::string& path);
  ~store();
  store(const store&) = delete;
  store& operator=(const store&) = delete;

  // Stores body under a new id, which is returned (and not inside body).
  std::string create(const std::string& kind, const nlohmann::json& body);
  void replace(const std::string& kind, const std::string& id, const nlohmann::json& body);
  [[nodiscard]] std::optional<nlohmann::json> get(const std::string& kind, const std::string& id);
  bool remove(const std::string& kind, const std::string& id);
  // Every document of kind whose "status" is from gets status to and the
  // given "detail", in one transaction. A document that cannot be read is
  // left as it is (its id listed), never a failure.
  struct status_change {
    int changed = 0;
    std::vector<std::string> unreadable;
  };
  status_change set_status_where(const std::string& kind, const std::string& from,
                                 const std::string& to, const std::string& detail);

  struct page {
    std::vector<std::pair<std::string, nlohmann::json>> items;  // (id, body), oldest first
    std::optional<std::string> next;                            // cursor of the next page
  };
  // Up to limit items created after the cursor (a previous page's next).
  [[nodiscard]] page list(const std::string& kind, int limit, const std::string& after = "");

  // A committed write to a table of its own: nullopt when it worked, else
  // why not (disk full, read-only file, locked).
  [[nodiscard]] std::optional<std::string> probe_write();

  // Large payloads (trajectories) kept apart from their resource.
  void put_blob(const std::string& id, const std::string& data);
  [[nodiscard]] std::optional<std::string> get_blob(const std::string& id);

  static constexpr int schema_version = 2;

 private:
  void execute(const char* sql);
  void migrate_to_status_column();
  std::string new_id(const std::string& kind);

  sqlite3* db_ = nullptr;
  std::mutex mutex_;
  std::uint64_t id_state_;
  std::int64_t probes_ = 0;
};

}  // namespace formation::api
