// sqlite_store's queue of sweep runs (store.hpp, "Sweeps"): the table
// sweep_runs. A claim is one UPDATE under SQLite's write lock, so servers
// sharing the file never get the same run; only the latest attempt
// completes one.
#include <string>

#include "formation/api/sqlite_store.hpp"
#include "sqlite_statement.hpp"
#include "store_rows.hpp"

namespace formation::api {

using detail::statement;

std::string sqlite_store::create_sweep(const nlohmann::json& body, const nlohmann::json& summary,
                                       std::int64_t runs) {
  const std::string text = body.dump();
  const std::string summary_text = summary.dump();
  const std::lock_guard lock(mutex_);
  reserve_locked(text.size() + summary_text.size() +
                 static_cast<std::size_t>(runs) * detail::sweep_run_row_bytes);
  std::string id = ids_->next("sweeps");
  execute("BEGIN IMMEDIATE;");
  try {
    {
      statement insert(db_,
                       "INSERT INTO resources(kind, id, body, status, summary) "
                       "VALUES('sweeps', ?, ?, ?, ?)");
      insert.bind(1, id).bind_unowned(2, text).bind(3, detail::status_of(body));
      insert.bind(4, summary_text);
      insert.step();
      statement queue(db_,
                      "WITH RECURSIVE i(n) AS (SELECT 0 UNION ALL SELECT n + 1 FROM i "
                      "WHERE n + 1 < ?) INSERT INTO sweep_runs(sweep_id, run_index) "
                      "SELECT ?, n FROM i ORDER BY n");
      queue.bind(1, runs).bind(2, id);
      queue.step();
    }  // finalized before the commit
    execute("COMMIT;");
  } catch (...) {
    rollback();
    throw;
  }
  return id;
}

std::optional<store::sweep_claim> sqlite_store::claim_sweep_run(const lease& holder) {
  const std::lock_guard lock(mutex_);
  statement claim(db_,
                  "UPDATE sweep_runs SET state = 'claimed', owner = ?, "
                  "expires_ms = " FORMATION_SQLITE_NOW_MS
                  " + ?, attempt = attempt + 1 "
                  "WHERE seq = (SELECT seq FROM sweep_runs WHERE state = 'queued' OR "
                  "(state = 'claimed' AND expires_ms < " FORMATION_SQLITE_NOW_MS
                  ") ORDER BY seq LIMIT 1) RETURNING sweep_id, run_index, attempt");
  claim.bind(1, holder.owner).bind(2, detail::lease_milliseconds(holder.seconds));
  if (!claim.step()) return std::nullopt;
  sweep_claim out{claim.text(0), claim.integer(1), claim.integer(2)};
  while (claim.step()) {
  }
  return out;
}

void sqlite_store::renew_sweep_runs(const lease& holder, const std::vector<sweep_claim>& claims) {
  if (claims.empty()) return;
  const std::lock_guard lock(mutex_);
  execute("BEGIN IMMEDIATE;");
  try {
    for (const sweep_claim& claim : claims) {
      statement renew(db_, "UPDATE sweep_runs SET expires_ms = " FORMATION_SQLITE_NOW_MS
                           " + ? WHERE sweep_id = ? AND run_index = ? AND owner = ? "
                           "AND attempt = ? AND state = 'claimed'");
      renew.bind(1, detail::lease_milliseconds(holder.seconds)).bind(2, claim.sweep_id);
      renew.bind(3, claim.index).bind(4, holder.owner).bind(5, claim.attempt);
      renew.step();
    }
    execute("COMMIT;");
  } catch (...) {
    rollback();
    throw;
  }
}

bool sqlite_store::complete_sweep_run(const sweep_claim& claim, const std::string& owner,
                                      const nlohmann::json& result) {
  const std::string text = result.dump();
  const std::lock_guard lock(mutex_);
  statement done(db_,
                 "UPDATE sweep_runs SET state = 'done', result = ?, expires_ms = NULL "
                 "WHERE sweep_id = ? AND run_index = ? AND owner = ? AND attempt = ? "
                 "AND state = 'claimed'");
  done.bind(1, text).bind(2, claim.sweep_id).bind(3, claim.index).bind(4, owner);
  done.bind(5, claim.attempt);
  done.step();
  return sqlite3_changes(db_) == 1;
}

store::sweep_counts sqlite_store::count_sweep_runs(const std::string& sweep_id) {
  const std::lock_guard lock(mutex_);
  statement select(db_, "SELECT state, count(*) FROM sweep_runs WHERE sweep_id = ? GROUP BY state");
  select.bind(1, sweep_id);
  sweep_counts out;
  while (select.step()) detail::add_sweep_count(out, select.text(0), select.integer(1));
  return out;
}

std::vector<std::pair<std::int64_t, nlohmann::json>> sqlite_store::sweep_results(
    const std::string& sweep_id, std::int64_t after, int limit) {
  const std::lock_guard lock(mutex_);
  statement select(db_,
                   "SELECT run_index, result FROM sweep_runs WHERE sweep_id = ? AND state = "
                   "'done' AND run_index > ? ORDER BY run_index LIMIT ?");
  select.bind(1, sweep_id).bind(2, after).bind(3, static_cast<std::int64_t>(limit));
  std::vector<std::pair<std::int64_t, nlohmann::json>> out;
  while (select.step()) {
    out.emplace_back(select.integer(0), nlohmann::json::parse(select.text(1), nullptr, false));
  }
  return out;
}

std::int64_t sqlite_store::cancel_sweep_runs(const std::string& sweep_id) {
  const std::lock_guard lock(mutex_);
  statement cancel(db_,
                   "UPDATE sweep_runs SET state = 'cancelled' WHERE sweep_id = ? AND "
                   "state = 'queued'");
  cancel.bind(1, sweep_id);
  cancel.step();
  return sqlite3_changes(db_);
}

}  // namespace formation::api
