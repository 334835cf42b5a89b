// sqlite_store's leases of runs in progress (store.hpp, "Runs"): the table
// run_leases, whose expiry is in milliseconds of SQLite's clock (the
// machine's, the same for every server sharing the file).
#include <string>

#include "formation/api/sqlite_store.hpp"
#include "sqlite_statement.hpp"
#include "store_rows.hpp"

namespace formation::api {

using detail::statement;

void sqlite_store::take_lease_locked(const std::string& id, const lease& holder) {
  statement insert(
      db_, "INSERT INTO run_leases(id, owner, expires_ms) VALUES(?, ?, " FORMATION_SQLITE_NOW_MS
           " + ?)");
  insert.bind(1, id).bind(2, holder.owner).bind(3, detail::lease_milliseconds(holder.seconds));
  insert.step();
}

store::renewal sqlite_store::renew_leases(const lease& holder,
                                          const std::vector<run_progress>& runs) {
  if (runs.empty()) return {};
  const std::lock_guard lock(mutex_);
  renewal out;
  execute("BEGIN IMMEDIATE;");
  try {
    for (const run_progress& run : runs) {
      statement update(db_, "UPDATE run_leases SET expires_ms = " FORMATION_SQLITE_NOW_MS
                            " + ?, progress = ? WHERE id = ? AND owner = ? "
                            "RETURNING cancel_requested");
      update.bind(1, detail::lease_milliseconds(holder.seconds)).bind_real(2, run.progress);
      update.bind(3, run.id).bind(4, holder.owner);
      if (!update.step()) {
        out.lost.push_back(run.id);
      } else if (update.integer(0) != 0) {
        out.cancel_requested.push_back(run.id);
      }
      while (update.step()) {
      }
    }
    execute("COMMIT;");
  } catch (...) {
    rollback();
    throw;
  }
  return out;
}

std::optional<store::lease_state> sqlite_store::lease_of(const std::string& id) {
  const std::lock_guard lock(mutex_);
  statement select(db_,
                   "SELECT owner, progress, cancel_requested, expires_ms < " FORMATION_SQLITE_NOW_MS
                   " FROM run_leases WHERE id = ?");
  select.bind(1, id);
  if (!select.step()) return std::nullopt;
  return lease_state{select.text(0), select.real(1), select.integer(2) != 0,
                     select.integer(3) != 0};
}

bool sqlite_store::request_cancel(const std::string& id) {
  const std::lock_guard lock(mutex_);
  statement update(db_, "UPDATE run_leases SET cancel_requested = 1 WHERE id = ?");
  update.bind(1, id);
  update.step();
  return sqlite3_changes(db_) > 0;
}

void sqlite_store::release_lease(const std::string& id, const std::string& owner) {
  const std::lock_guard lock(mutex_);
  statement erase(db_, "DELETE FROM run_leases WHERE id = ? AND owner = ?");
  erase.bind(1, id).bind(2, owner);
  erase.step();
}

// BEGIN IMMEDIATE takes the write lock before the read, so that a run's end
// committed by another connection is either seen or waited for.
store::status_change sqlite_store::interrupt_abandoned_runs(const std::string& kind,
                                                            const std::string& detail,
                                                            const std::string& restarting_owner) {
  const std::lock_guard lock(mutex_);
  status_change out;
  execute("BEGIN IMMEDIATE;");
  try {
    std::vector<std::pair<std::string, std::string>> rows;
    {
      statement select(db_,
                       "SELECT r.id, r.body FROM resources r LEFT JOIN run_leases l ON l.id = r.id "
                       "WHERE r.kind = ? AND r.status = 'running' AND (l.id IS NULL OR "
                       "l.owner = ? OR l.expires_ms < " FORMATION_SQLITE_NOW_MS ")");
      select.bind(1, kind).bind(2, restarting_owner);
      while (select.step()) rows.emplace_back(select.text(0), select.text(1));
    }
    for (const auto& [id, text] : rows) {
      statement erase(db_, "DELETE FROM run_leases WHERE id = ?");
      erase.bind(1, id);
      erase.step();
      nlohmann::json body = nlohmann::json::parse(text, nullptr, false);
      if (!body.is_object()) {
        // unreadable: its column changes, so that it is not read again
        out.unreadable.push_back(id);
        statement update(db_, "UPDATE resources SET status = 'interrupted' WHERE id = ?");
        update.bind(1, id);
        update.step();
        continue;
      }
      body["status"] = "interrupted";
      body["detail"] = detail;
      statement update(db_, "UPDATE resources SET body = ?, status = 'interrupted' WHERE id = ?");
      update.bind(1, body.dump()).bind(2, id);
      update.step();
      ++out.changed;
    }
    execute("COMMIT;");
  } catch (...) {
    rollback();
    throw;
  }
  return out;
}

}  // namespace formation::api
