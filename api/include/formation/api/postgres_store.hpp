#pragma once
// The shared engine: a PostgreSQL database (libpq), which servers on any
// number of machines can use at once. The schema is that of sqlite_store
// (documents and trajectory chunks as TEXT), migrated at start-up under an
// advisory lock, so that servers starting together do not race. A commit is
// durable when it returns (synchronous_commit on) unless the write asked
// for durability::with_next_sync. One connection, serialized by a mutex,
// and opened again if the server dropped it.
#include <memory>
#include <mutex>

#include "formation/api/store.hpp"

namespace formation::api {

namespace detail {
class id_generator;
class pg_connection;
}  // namespace detail

class postgres_store final : public store {
 public:
  // `url`: a libpq connection URI (postgresql://user@host:port/database).
  explicit postgres_store(const std::string& url);
  ~postgres_store() override;
  postgres_store(const postgres_store&) = delete;
  postgres_store& operator=(const postgres_store&) = delete;

  std::string create(const std::string& kind, const nlohmann::json& body,
                     const std::optional<nlohmann::json>& summary = std::nullopt,
                     durability when = durability::at_commit) override;
  void sync() override;
  void replace(const std::string& kind, const std::string& id, const nlohmann::json& body) override;
  [[nodiscard]] std::optional<std::string> get_text(const std::string& kind,
                                                    const std::string& id) override;
  bool remove(const std::string& kind, const std::string& id) override;
  std::string create_run(const std::string& kind, const nlohmann::json& body,
                         const lease& holder) override;
  renewal renew_leases(const lease& holder, const std::vector<run_progress>& runs) override;
  [[nodiscard]] std::optional<lease_state> lease_of(const std::string& id) override;
  bool request_cancel(const std::string& id) override;
  void release_lease(const std::string& id, const std::string& owner) override;
  status_change interrupt_abandoned_runs(const std::string& kind, const std::string& detail,
                                         const std::string& restarting_owner) override;
  std::string create_sweep(const nlohmann::json& body, const nlohmann::json& summary,
                           std::int64_t runs) override;
  std::optional<sweep_claim> claim_sweep_run(const lease& holder) override;
  void renew_sweep_runs(const lease& holder, const std::vector<sweep_claim>& claims) override;
  bool complete_sweep_run(const sweep_claim& claim, const std::string& owner,
                          const nlohmann::json& result) override;
  [[nodiscard]] sweep_counts count_sweep_runs(const std::string& sweep_id) override;
  [[nodiscard]] std::vector<std::pair<std::int64_t, nlohmann::json>> sweep_results(
      const std::string& sweep_id, std::int64_t after, int limit) override;
  std::int64_t cancel_sweep_runs(const std::string& sweep_id) override;
  // NOTIFY formation_sweeps with every queued sweep; a connection of its
  // own LISTENs.
  [[nodiscard]] bool announces_sweeps() const noexcept override { return true; }
  bool wait_for_queued_sweeps(double seconds) override;
  [[nodiscard]] page list(const std::string& kind, int limit,
                          const std::string& after = "") override;
  [[nodiscard]] std::vector<std::string> ids(const std::string& kind, int limit) override;
  std::vector<std::string> fill_summaries(const std::string& kind,
                                          const document_fn& summarize) override;
  std::vector<std::string> upgrade_documents(const std::string& kind,
                                             const document_fn& upgrade) override;
  [[nodiscard]] std::optional<std::string> probe_write() override;
  void put_trajectory_chunk(const std::string& id, std::int64_t index,
                            const trajectory_chunk& chunk) override;
  [[nodiscard]] std::optional<trajectory_chunk> trajectory_chunk_at(const std::string& id,
                                                                    std::int64_t index) override;
  [[nodiscard]] std::optional<std::string> trajectory_column_at(const std::string& id,
                                                                std::int64_t index,
                                                                const std::string& column) override;
  void remove_trajectory(const std::string& id) override;
  void replace_with_last_chunk(const std::string& kind, const std::string& id,
                               const nlohmann::json& body, std::int64_t index,
                               const trajectory_chunk& chunk) override;
  // The disk that the tables and their indexes take (pg_total_relation_size):
  // what deletes free is reused once autovacuum has passed, but the files
  // do not shrink.
  [[nodiscard]] std::int64_t used_bytes() override;

 private:
  void migrate();
  // With mutex_ held: a new document (and its lease), its id returned.
  std::string insert_document(const std::string& kind, const std::string& text,
                              const std::optional<std::string>& status,
                              const std::optional<std::string>& summary, durability when,
                              const lease* holder);
  void take_lease(const std::string& id, const lease& holder);  // inside a transaction
  // With mutex_ held: the connection, opened again if it was lost.
  detail::pg_connection& connection();
  void insert_chunk(const std::string& id, std::int64_t index, const trajectory_chunk& chunk);
  void update_body(const std::string& kind, const std::string& id, const nlohmann::json& body);
  void write_probe();
  void reserve(std::size_t bytes);  // store_full unless bytes more fit
  std::int64_t used_bytes_locked();

  std::unique_ptr<detail::pg_connection> connection_;
  std::mutex mutex_;
  std::unique_ptr<detail::id_generator> ids_;
  const std::string url_;
  std::mutex listener_mutex_;
  std::unique_ptr<detail::pg_connection> listener_;  // opened by the first wait
};

}  // namespace formation::api
