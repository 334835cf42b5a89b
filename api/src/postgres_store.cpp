#include "formation/api/postgres_store.hpp"

#include <array>
#include <stdexcept>
#include <vector>

#include "pg_connection.hpp"
#include "store_rows.hpp"

namespace formation::api {
namespace {

using detail::number;
using detail::pg_connection;
using detail::pg_result;
using detail::status_of;

// The migrations to each schema version, the same versions as
// sqlite_store's; a database starts at 0.
constexpr std::array<const char*, store::schema_version> migrations = {
    // 1: documents by kind, in creation order
    "CREATE TABLE resources ("
    "  seq BIGSERIAL PRIMARY KEY,"
    "  kind TEXT NOT NULL, id TEXT NOT NULL UNIQUE, body TEXT NOT NULL);"
    "CREATE INDEX resources_by_kind ON resources(kind, seq);",
    // 2: a document's "status" as a column; the write probe
    "ALTER TABLE resources ADD COLUMN status TEXT;"
    "CREATE INDEX resources_by_status ON resources(kind, status);"
    "CREATE TABLE write_probe (id INTEGER PRIMARY KEY, at BIGINT NOT NULL);",
    // 3: summaries for listings; trajectories in chunks
    "ALTER TABLE resources ADD COLUMN summary TEXT;"
    "CREATE TABLE trajectory_chunks ("
    "  id TEXT NOT NULL, seq BIGINT NOT NULL,"
    "  t TEXT NOT NULL, z TEXT NOT NULL, xi TEXT NOT NULL, velocity TEXT NOT NULL,"
    "  error TEXT NOT NULL, min_distance TEXT NOT NULL,"
    "  PRIMARY KEY (id, seq));",
    // 4: the leases of runs in progress (postgres_store_leases.cpp)...
    "CREATE TABLE run_leases ("
    "  id TEXT PRIMARY KEY, owner TEXT NOT NULL, expires_ms BIGINT NOT NULL,"
    "  progress DOUBLE PRECISION NOT NULL DEFAULT 0,"
    "  cancel_requested INTEGER NOT NULL DEFAULT 0);"
    // ... and the queue of sweeps' runs (postgres_store_sweeps.cpp)
    "CREATE TABLE sweep_runs ("
    "  seq BIGSERIAL PRIMARY KEY,"
    "  sweep_id TEXT NOT NULL, run_index BIGINT NOT NULL,"
    "  state TEXT NOT NULL DEFAULT 'queued',"
    "  owner TEXT, expires_ms BIGINT, attempt BIGINT NOT NULL DEFAULT 0, result TEXT,"
    "  UNIQUE (sweep_id, run_index));"
    "CREATE INDEX sweep_runs_open ON sweep_runs(seq) WHERE state IN ('queued', 'claimed');"};

// The key of the advisory lock that start-up migrations take.
constexpr const char* migration_lock = "SELECT pg_advisory_xact_lock(7316021)";

}  // namespace

postgres_store::postgres_store(const std::string& url)
    : connection_(std::make_unique<pg_connection>(url)),
      ids_(std::make_unique<detail::id_generator>()),
      url_(url) {
  migrate();
}

postgres_store::~postgres_store() = default;

// Under the advisory lock, in one transaction: the version read, the
// missing migrations applied, the new version written. A second server
// starting meanwhile waits, then finds the schema current.
void postgres_store::migrate() {
  const std::lock_guard lock(mutex_);
  pg_connection& c = *connection_;
  c.transaction([&] {
    c.exec(migration_lock);
    c.exec("CREATE TABLE IF NOT EXISTS formation_schema (version INTEGER NOT NULL)");
    const pg_result found = c.exec("SELECT version FROM formation_schema");
    const std::int64_t version = found.rows() == 0 ? 0 : found.integer(0, 0);
    if (version > schema_version) {
      throw std::runtime_error("the database has schema version " + number(version) +
                               ", newer than this server's " + number(schema_version));
    }
    for (std::int64_t v = version; v < schema_version; ++v) {
      c.run_script(migrations[static_cast<std::size_t>(v)]);
    }
    c.exec("DELETE FROM formation_schema");
    c.exec("INSERT INTO formation_schema(version) VALUES($1::integer)", {number(schema_version)});
  });
}

pg_connection& postgres_store::connection() {
  connection_->reconnect_if_lost();
  return *connection_;
}

std::string postgres_store::create(const std::string& kind, const nlohmann::json& body,
                                   const std::optional<nlohmann::json>& summary, durability when) {
  const std::string text = body.dump();
  const std::optional<std::string> summary_text =
      summary ? std::optional<std::string>(summary->dump()) : std::nullopt;
  const std::lock_guard lock(mutex_);
  return insert_document(kind, text, status_of(body), summary_text, when, nullptr);
}

std::string postgres_store::create_run(const std::string& kind, const nlohmann::json& body,
                                       const lease& holder) {
  const std::string text = body.dump();
  const std::lock_guard lock(mutex_);
  return insert_document(kind, text, status_of(body), std::nullopt, durability::with_next_sync,
                         &holder);
}

std::string postgres_store::insert_document(const std::string& kind, const std::string& text,
                                            const std::optional<std::string>& status,
                                            const std::optional<std::string>& summary,
                                            durability when, const lease* holder) {
  pg_connection& c = connection();
  reserve(text.size() + (summary ? summary->size() : 0));
  std::string id = ids_->next(kind);
  const char* insert =
      "INSERT INTO resources(kind, id, body, status, summary) VALUES($1, $2, $3, $4, $5)";
  if (when == durability::at_commit && holder == nullptr) {
    c.exec(insert, {kind, id, text, status, summary});
    return id;
  }
  c.transaction([&] {
    // A commit without synchronous_commit does not wait for the WAL's
    // flush; the next commit that does flushes this one's record with its own.
    if (when == durability::with_next_sync) c.exec("SET LOCAL synchronous_commit = off");
    c.exec(insert, {kind, id, text, status, summary});
    if (holder != nullptr) take_lease(id, *holder);
  });
  return id;
}

void postgres_store::sync() {
  const std::lock_guard lock(mutex_);
  connection();
  write_probe();
}

void postgres_store::write_probe() {
  connection_->exec(
      "INSERT INTO write_probe(id, at) VALUES(1, 1) "
      "ON CONFLICT (id) DO UPDATE SET at = write_probe.at + 1");
}

void postgres_store::update_body(const std::string& kind, const std::string& id,
                                 const nlohmann::json& body) {
  connection_->exec("UPDATE resources SET body = $1, status = $2 WHERE kind = $3 AND id = $4",
                    {body.dump(), status_of(body), kind, id});
}

void postgres_store::replace(const std::string& kind, const std::string& id,
                             const nlohmann::json& body) {
  const std::lock_guard lock(mutex_);
  connection();
  update_body(kind, id, body);
}

std::optional<std::string> postgres_store::get_text(const std::string& kind,
                                                    const std::string& id) {
  const std::lock_guard lock(mutex_);
  const pg_result r =
      connection().exec("SELECT body FROM resources WHERE kind = $1 AND id = $2", {kind, id});
  if (r.rows() == 0) return std::nullopt;
  return r.text(0, 0);
}

bool postgres_store::remove(const std::string& kind, const std::string& id) {
  const std::lock_guard lock(mutex_);
  pg_connection& c = connection();
  return c.transaction([&] {
    const pg_result erased =
        c.exec("DELETE FROM resources WHERE kind = $1 AND id = $2", {kind, id});
    c.exec("DELETE FROM trajectory_chunks WHERE id = $1", {id});
    c.exec("DELETE FROM run_leases WHERE id = $1", {id});
    c.exec("DELETE FROM sweep_runs WHERE sweep_id = $1", {id});
    return erased.affected() > 0;
  });
}

store::page postgres_store::list(const std::string& kind, int limit, const std::string& after) {
  const std::lock_guard lock(mutex_);
  pg_connection& c = connection();
  std::int64_t from = 0;
  if (!after.empty()) {
    const pg_result cursor =
        c.exec("SELECT seq FROM resources WHERE kind = $1 AND id = $2", {kind, after});
    if (cursor.rows() > 0) from = cursor.integer(0, 0);
  }
  const pg_result r = c.exec(
      "SELECT id, summary FROM resources WHERE kind = $1 AND seq > $2::bigint "
      "AND summary IS NOT NULL ORDER BY seq LIMIT $3::bigint",
      {kind, number(from), number(static_cast<std::int64_t>(limit) + 1)});
  page out;
  for (int i = 0; i < r.rows(); ++i) {
    if (static_cast<int>(out.items.size()) == limit) {
      out.next = out.items.back().first;
      break;
    }
    nlohmann::json summary = nlohmann::json::parse(r.text(i, 1), nullptr, false);
    if (summary.is_discarded()) continue;  // unreadable: left out of listings
    out.items.emplace_back(r.text(i, 0), std::move(summary));
  }
  return out;
}

std::vector<std::string> postgres_store::ids(const std::string& kind, int limit) {
  const std::lock_guard lock(mutex_);
  const pg_result r =
      connection().exec("SELECT id FROM resources WHERE kind = $1 ORDER BY seq LIMIT $2::bigint",
                        {kind, number(limit)});
  return r.texts(0);
}

std::vector<std::string> postgres_store::fill_summaries(const std::string& kind,
                                                        const document_fn& summarize) {
  const std::lock_guard lock(mutex_);
  pg_connection& c = connection();
  const pg_result found =
      c.exec("SELECT id FROM resources WHERE kind = $1 AND summary IS NULL", {kind});
  std::vector<std::string> unreadable;
  for (int i = 0; i < found.rows(); ++i) {  // one document held at a time
    const std::string id = found.text(i, 0);
    const pg_result row = c.exec("SELECT body FROM resources WHERE id = $1", {id});
    if (row.rows() == 0) continue;
    const nlohmann::json body = nlohmann::json::parse(row.text(0, 0), nullptr, false);
    const std::optional<nlohmann::json> summary = body.is_object() ? summarize(body) : std::nullopt;
    if (!summary) {
      unreadable.push_back(id);
      continue;
    }
    c.exec("UPDATE resources SET summary = $1 WHERE id = $2", {summary->dump(), id});
  }
  return unreadable;
}

std::vector<std::string> postgres_store::upgrade_documents(const std::string& kind,
                                                           const document_fn& upgrade) {
  std::vector<std::string> ids;
  {
    const std::lock_guard lock(mutex_);
    ids =
        connection().exec("SELECT id FROM resources WHERE kind = $1 ORDER BY seq", {kind}).texts(0);
  }
  std::vector<std::string> unreadable;
  for (const std::string& id : ids) {
    const std::lock_guard lock(mutex_);
    pg_connection& c = connection();
    const pg_result row = c.exec("SELECT body FROM resources WHERE id = $1", {id});
    if (row.rows() == 0) continue;
    const nlohmann::json body = nlohmann::json::parse(row.text(0, 0), nullptr, false);
    if (!body.is_object()) {
      unreadable.push_back(id);
      continue;
    }
    const std::optional<nlohmann::json> upgraded = upgrade(body);
    if (!upgraded) continue;
    c.exec("UPDATE resources SET body = $1 WHERE id = $2", {upgraded->dump(), id});
  }
  return unreadable;
}

std::optional<std::string> postgres_store::probe_write() {
  const std::lock_guard lock(mutex_);
  try {
    connection();
    write_probe();
    return std::nullopt;
  } catch (const std::exception& e) {
    return std::string(e.what());
  }
}

void postgres_store::insert_chunk(const std::string& id, std::int64_t index,
                                  const trajectory_chunk& chunk) {
  connection_->exec(
      "INSERT INTO trajectory_chunks(id, seq, t, z, xi, velocity, error, min_distance) "
      "VALUES($1, $2::bigint, $3, $4, $5, $6, $7, $8) "
      "ON CONFLICT (id, seq) DO UPDATE SET t = EXCLUDED.t, z = EXCLUDED.z, xi = EXCLUDED.xi, "
      "velocity = EXCLUDED.velocity, error = EXCLUDED.error, "
      "min_distance = EXCLUDED.min_distance",
      {id, number(index), chunk.t, chunk.z, chunk.xi, chunk.velocity, chunk.error,
       chunk.min_distance});
}

void postgres_store::put_trajectory_chunk(const std::string& id, std::int64_t index,
                                          const trajectory_chunk& chunk) {
  const std::lock_guard lock(mutex_);
  connection();
  reserve(chunk.bytes());
  insert_chunk(id, index, chunk);
}

void postgres_store::replace_with_last_chunk(const std::string& kind, const std::string& id,
                                             const nlohmann::json& body, std::int64_t index,
                                             const trajectory_chunk& chunk) {
  const std::lock_guard lock(mutex_);
  pg_connection& c = connection();
  reserve(chunk.bytes());
  c.transaction([&] {
    insert_chunk(id, index, chunk);
    update_body(kind, id, body);
  });
}

std::optional<trajectory_chunk> postgres_store::trajectory_chunk_at(const std::string& id,
                                                                    std::int64_t index) {
  const std::lock_guard lock(mutex_);
  const pg_result r = connection().exec(
      "SELECT t, z, xi, velocity, error, min_distance FROM trajectory_chunks "
      "WHERE id = $1 AND seq = $2::bigint",
      {id, number(index)});
  if (r.rows() == 0) return std::nullopt;
  return trajectory_chunk{r.text(0, 0), r.text(0, 1), r.text(0, 2),
                          r.text(0, 3), r.text(0, 4), r.text(0, 5)};
}

std::optional<std::string> postgres_store::trajectory_column_at(const std::string& id,
                                                                std::int64_t index,
                                                                const std::string& column) {
  const char* name = detail::trajectory_column(column);
  if (name == nullptr) throw std::invalid_argument("no trajectory column " + column);
  // The column name is one of six constants, never the caller's text.
  const std::string sql =
      std::string("SELECT ") + name + " FROM trajectory_chunks WHERE id = $1 AND seq = $2::bigint";
  const std::lock_guard lock(mutex_);
  const pg_result r = connection().exec(sql.c_str(), {id, number(index)});
  if (r.rows() == 0) return std::nullopt;
  return r.text(0, 0);
}

void postgres_store::remove_trajectory(const std::string& id) {
  const std::lock_guard lock(mutex_);
  connection().exec("DELETE FROM trajectory_chunks WHERE id = $1", {id});
}

std::int64_t postgres_store::used_bytes() {
  const std::lock_guard lock(mutex_);
  connection();
  return used_bytes_locked();
}

std::int64_t postgres_store::used_bytes_locked() {
  const pg_result r = connection_->exec(
      "SELECT pg_total_relation_size('resources') + pg_total_relation_size('trajectory_chunks')");
  return r.integer(0, 0);
}

void postgres_store::reserve(std::size_t bytes) {
  if (max_bytes() <= 0) return;
  check_room(used_bytes_locked(), bytes);
}

}  // namespace formation::api
