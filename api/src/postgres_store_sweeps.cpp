// postgres_store's queue of sweep runs (store.hpp, "Sweeps"): the table
// sweep_runs, claimed with FOR UPDATE SKIP LOCKED so that servers claiming
// at once get different runs, and completed only by the latest attempt.
#include <string>

#include "formation/api/postgres_store.hpp"
#include "pg_connection.hpp"
#include "store_rows.hpp"

namespace formation::api {
using detail::number;
using detail::pg_connection;
using detail::pg_result;

std::string postgres_store::create_sweep(const nlohmann::json& body, const nlohmann::json& summary,
                                         std::int64_t runs) {
  const std::string text = body.dump();
  const std::string summary_text = summary.dump();
  const std::lock_guard lock(mutex_);
  pg_connection& c = connection();
  reserve(text.size() + summary_text.size() +
          static_cast<std::size_t>(runs) * detail::sweep_run_row_bytes);
  std::string id = ids_->next("sweeps");
  c.transaction([&] {
    c.exec(
        "INSERT INTO resources(kind, id, body, status, summary) VALUES('sweeps', $1, $2, $3, $4)",
        {id, text, detail::status_of(body), summary_text});
    c.exec(
        "INSERT INTO sweep_runs(sweep_id, run_index) "
        "SELECT $1, i FROM generate_series(0, $2::bigint - 1) AS i ORDER BY i",
        {id, number(runs)});
    c.exec("NOTIFY formation_sweeps");  // delivered at the commit
  });
  return id;
}

bool postgres_store::wait_for_queued_sweeps(double seconds) {
  const std::lock_guard lock(listener_mutex_);
  try {
    if (!listener_) {
      listener_ = std::make_unique<pg_connection>(url_);
      listener_->exec("LISTEN formation_sweeps");
    }
    return listener_->wait_for_notification(static_cast<int>(seconds * 1000.0));
  } catch (const std::exception&) {
    listener_.reset();  // opened again by the next wait
    throw;
  }
}

std::optional<store::sweep_claim> postgres_store::claim_sweep_run(const lease& holder) {
  const std::lock_guard lock(mutex_);
  const pg_result r = connection().exec(
      "UPDATE sweep_runs SET state = 'claimed', owner = $1, "
      "expires_ms = " FORMATION_PG_NOW_MS
      " + $2::bigint, attempt = attempt + 1 "
      "WHERE seq = (SELECT seq FROM sweep_runs WHERE state = 'queued' OR (state = 'claimed' "
      "AND expires_ms < " FORMATION_PG_NOW_MS
      ") ORDER BY seq LIMIT 1 FOR UPDATE SKIP LOCKED) "
      "RETURNING sweep_id, run_index, attempt",
      {holder.owner, number(detail::lease_milliseconds(holder.seconds))});
  if (r.rows() == 0) return std::nullopt;
  return sweep_claim{r.text(0, 0), r.integer(0, 1), r.integer(0, 2)};
}

void postgres_store::renew_sweep_runs(const lease& holder, const std::vector<sweep_claim>& claims) {
  if (claims.empty()) return;
  const std::lock_guard lock(mutex_);
  pg_connection& c = connection();
  const std::string extension = number(detail::lease_milliseconds(holder.seconds));
  c.transaction([&] {
    for (const sweep_claim& claim : claims) {
      c.exec("UPDATE sweep_runs SET expires_ms = " FORMATION_PG_NOW_MS
             " + $1::bigint WHERE sweep_id = $2 AND run_index = $3::bigint AND owner = $4 "
             "AND attempt = $5::bigint AND state = 'claimed'",
             {extension, claim.sweep_id, number(claim.index), holder.owner, number(claim.attempt)});
    }
  });
}

bool postgres_store::complete_sweep_run(const sweep_claim& claim, const std::string& owner,
                                        const nlohmann::json& result) {
  const std::lock_guard lock(mutex_);
  return connection()
             .exec(
                 "UPDATE sweep_runs SET state = 'done', result = $1, expires_ms = NULL "
                 "WHERE sweep_id = $2 AND run_index = $3::bigint AND owner = $4 "
                 "AND attempt = $5::bigint AND state = 'claimed'",
                 {result.dump(), claim.sweep_id, number(claim.index), owner, number(claim.attempt)})
             .affected() == 1;
}

store::sweep_counts postgres_store::count_sweep_runs(const std::string& sweep_id) {
  const std::lock_guard lock(mutex_);
  const pg_result r = connection().exec(
      "SELECT state, count(*) FROM sweep_runs WHERE sweep_id = $1 GROUP BY state", {sweep_id});
  sweep_counts out;
  for (int i = 0; i < r.rows(); ++i) detail::add_sweep_count(out, r.text(i, 0), r.integer(i, 1));
  return out;
}

std::vector<std::pair<std::int64_t, nlohmann::json>> postgres_store::sweep_results(
    const std::string& sweep_id, std::int64_t after, int limit) {
  const std::lock_guard lock(mutex_);
  const pg_result r = connection().exec(
      "SELECT run_index, result FROM sweep_runs WHERE sweep_id = $1 AND state = 'done' "
      "AND run_index > $2::bigint ORDER BY run_index LIMIT $3::bigint",
      {sweep_id, number(after), number(limit)});
  std::vector<std::pair<std::int64_t, nlohmann::json>> out;
  out.reserve(static_cast<std::size_t>(r.rows()));
  for (int i = 0; i < r.rows(); ++i) {
    out.emplace_back(r.integer(i, 0), nlohmann::json::parse(r.text(i, 1), nullptr, false));
  }
  return out;
}

std::int64_t postgres_store::cancel_sweep_runs(const std::string& sweep_id) {
  const std::lock_guard lock(mutex_);
  return connection()
      .exec("UPDATE sweep_runs SET state = 'cancelled' WHERE sweep_id = $1 AND state = 'queued'",
            {sweep_id})
      .affected();
}

}  // namespace formation::api
