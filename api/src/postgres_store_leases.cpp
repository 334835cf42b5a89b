// postgres_store's leases of runs in progress (store.hpp, "Runs"): the
// table run_leases, whose expiry is in milliseconds of the database's clock.
#include <cstdio>
#include <string>

#include "formation/api/postgres_store.hpp"
#include "pg_connection.hpp"
#include "store_rows.hpp"

namespace formation::api {
namespace {

using detail::number;
using detail::pg_connection;
using detail::pg_result;

std::string real(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", value);
  return text;
}

}  // namespace

void postgres_store::take_lease(const std::string& id, const lease& holder) {
  connection_->exec(
      "INSERT INTO run_leases(id, owner, expires_ms) VALUES($1, $2, " FORMATION_PG_NOW_MS
      " + $3::bigint)",
      {id, holder.owner, number(detail::lease_milliseconds(holder.seconds))});
}

store::renewal postgres_store::renew_leases(const lease& holder,
                                            const std::vector<run_progress>& runs) {
  if (runs.empty()) return {};
  const std::lock_guard lock(mutex_);
  pg_connection& c = connection();
  return c.transaction([&] {
    renewal out;
    const std::string extension = number(detail::lease_milliseconds(holder.seconds));
    for (const run_progress& run : runs) {
      const std::string progress = real(run.progress);
      const pg_result r =
          c.exec("UPDATE run_leases SET expires_ms = " FORMATION_PG_NOW_MS
                 " + $1::bigint, progress = $2::double precision WHERE id = $3 AND owner = $4 "
                 "RETURNING cancel_requested",
                 {extension, progress, run.id, holder.owner});
      if (r.rows() == 0) {
        out.lost.push_back(run.id);
      } else if (r.integer(0, 0) != 0) {
        out.cancel_requested.push_back(run.id);
      }
    }
    return out;
  });
}

std::optional<store::lease_state> postgres_store::lease_of(const std::string& id) {
  const std::lock_guard lock(mutex_);
  const pg_result r = connection().exec(
      "SELECT owner, progress, cancel_requested, (expires_ms < " FORMATION_PG_NOW_MS
      ")::integer FROM run_leases WHERE id = $1",
      {id});
  if (r.rows() == 0) return std::nullopt;
  return lease_state{r.text(0, 0), std::stod(r.text(0, 1)), r.integer(0, 2) != 0,
                     r.integer(0, 3) != 0};
}

bool postgres_store::request_cancel(const std::string& id) {
  const std::lock_guard lock(mutex_);
  return connection()
             .exec("UPDATE run_leases SET cancel_requested = 1 WHERE id = $1", {id})
             .affected() > 0;
}

void postgres_store::release_lease(const std::string& id, const std::string& owner) {
  const std::lock_guard lock(mutex_);
  connection().exec("DELETE FROM run_leases WHERE id = $1 AND owner = $2", {id, owner});
}

// The rows are locked (FOR UPDATE OF r) so that a run's end committed
// meanwhile is either seen, and the document left alone, or waited for.
store::status_change postgres_store::interrupt_abandoned_runs(const std::string& kind,
                                                              const std::string& detail,
                                                              const std::string& restarting_owner) {
  const std::lock_guard lock(mutex_);
  pg_connection& c = connection();
  return c.transaction([&] {
    status_change out;
    const pg_result rows = c.exec(
        "SELECT r.id, r.body FROM resources r LEFT JOIN run_leases l ON l.id = r.id "
        "WHERE r.kind = $1 AND r.status = 'running' AND (l.id IS NULL OR l.owner = $2 "
        "OR l.expires_ms < " FORMATION_PG_NOW_MS ") FOR UPDATE OF r",
        {kind, restarting_owner});
    for (int i = 0; i < rows.rows(); ++i) {
      const std::string id = rows.text(i, 0);
      nlohmann::json body = nlohmann::json::parse(rows.text(i, 1), nullptr, false);
      c.exec("DELETE FROM run_leases WHERE id = $1", {id});
      if (!body.is_object()) {
        // unreadable: its column changes, so that it is not read again
        out.unreadable.push_back(id);
        c.exec("UPDATE resources SET status = 'interrupted' WHERE id = $1", {id});
        continue;
      }
      body["status"] = "interrupted";
      body["detail"] = detail;
      c.exec("UPDATE resources SET body = $1, status = 'interrupted' WHERE id = $2",
             {body.dump(), id});
      ++out.changed;
    }
    return out;
  });
}

}  // namespace formation::api
