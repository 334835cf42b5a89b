#include "formation/api/postgres_store.hpp"

#include <libpq-fe.h>

#include <array>
#include <cstdlib>
#include <initializer_list>
#include <stdexcept>
#include <type_traits>
#include <utility>
#include <vector>

#include "store_rows.hpp"

namespace formation::api {
namespace detail {

// A statement's parameter: text, or SQL NULL. Text parameters go to libpq
// NUL-terminated, so a text holding a NUL byte is refused (documents never
// do: JSON writes it as \u0000).
class pg_param {
 public:
  // Implicit, so that a statement's parameters are a braced list of texts.
  pg_param(const std::string& text) : text_(&text) {}
  pg_param(const std::optional<std::string>& text) : text_(text ? &*text : nullptr) {}
  [[nodiscard]] const char* value() const {
    if (text_ == nullptr) return nullptr;
    if (text_->find('\0') != std::string::npos) {
      throw std::invalid_argument("a text with a NUL byte cannot be stored");
    }
    return text_->c_str();
  }

 private:
  const std::string* text_;
};

class pg_result {
 public:
  explicit pg_result(PGresult* r) : result_(r) {}
  ~pg_result() { PQclear(result_); }
  pg_result(pg_result&& other) noexcept : result_(std::exchange(other.result_, nullptr)) {}
  pg_result& operator=(pg_result&& other) noexcept {
    std::swap(result_, other.result_);
    return *this;
  }
  pg_result(const pg_result&) = delete;
  pg_result& operator=(const pg_result&) = delete;

  [[nodiscard]] PGresult* raw() const { return result_; }
  [[nodiscard]] int rows() const { return PQntuples(result_); }
  [[nodiscard]] bool is_null(int row, int column) const {
    return PQgetisnull(result_, row, column) != 0;
  }
  [[nodiscard]] std::string text(int row, int column) const {
    return {PQgetvalue(result_, row, column),
            static_cast<std::size_t>(PQgetlength(result_, row, column))};
  }
  // Column `column` of every row.
  [[nodiscard]] std::vector<std::string> texts(int column) const {
    std::vector<std::string> out;
    out.reserve(static_cast<std::size_t>(rows()));
    for (int i = 0; i < rows(); ++i) out.push_back(text(i, column));
    return out;
  }
  [[nodiscard]] std::int64_t integer(int row, int column) const {
    return std::stoll(text(row, column));
  }
  // The number of rows an INSERT, UPDATE or DELETE touched.
  [[nodiscard]] long affected() const { return std::atol(PQcmdTuples(result_)); }

 private:
  PGresult* result_;
};

class pg_connection {
 public:
  explicit pg_connection(const std::string& url) : conn_(PQconnectdb(url.c_str())) {
    if (conn_ == nullptr) throw std::runtime_error("cannot connect to the database: out of memory");
    if (PQstatus(conn_) != CONNECTION_OK) {
      const std::string message = PQerrorMessage(conn_);
      PQfinish(conn_);
      throw std::runtime_error("cannot connect to the database: " + message);
    }
  }
  ~pg_connection() { PQfinish(conn_); }
  pg_connection(const pg_connection&) = delete;
  pg_connection& operator=(const pg_connection&) = delete;

  // A connection found lost before a statement (the server restarted, or
  // ended the session) is opened again; failing that, the error says why.
  void reconnect_if_lost() {
    if (PQstatus(conn_) == CONNECTION_OK) return;
    PQreset(conn_);
    if (PQstatus(conn_) != CONNECTION_OK) {
      throw std::runtime_error(std::string("the database is unreachable: ") +
                               PQerrorMessage(conn_));
    }
  }

  // A statement outside a transaction that fails because the connection
  // was lost meanwhile is sent once more on a new one. Inside a
  // transaction the error goes on: the transaction is gone with the
  // connection.
  pg_result exec(const char* sql, std::initializer_list<pg_param> params = {}) {
    std::vector<const char*> values;
    values.reserve(params.size());
    for (const pg_param& p : params) values.push_back(p.value());
    pg_result r = send(sql, values);
    if (!succeeded(r) && PQstatus(conn_) == CONNECTION_BAD && !in_transaction_) {
      reconnect_if_lost();
      r = send(sql, values);
    }
    if (!succeeded(r)) fail(r);
    return r;
  }

  // Constant SQL of several statements, without parameters (the
  // migrations): the simple query protocol, which takes them at once.
  void run_script(const char* sql) {
    const pg_result r(PQexec(conn_, sql));
    if (!succeeded(r)) fail(r);
  }

  // Runs f in a transaction: committed when f returns, rolled back when it
  // throws (the exception goes on).
  template <class F>
  auto transaction(F&& f) {
    exec("BEGIN");
    in_transaction_ = true;
    try {
      if constexpr (std::is_void_v<decltype(f())>) {
        f();
        exec("COMMIT");
        in_transaction_ = false;
      } else {
        auto out = f();
        exec("COMMIT");
        in_transaction_ = false;
        return out;
      }
    } catch (...) {
      in_transaction_ = false;
      PQclear(PQexec(conn_, "ROLLBACK"));
      throw;
    }
  }

 private:
  pg_result send(const char* sql, const std::vector<const char*>& values) {
    return pg_result(PQexecParams(conn_, sql, static_cast<int>(values.size()), nullptr,
                                  values.data(), nullptr, nullptr, 0));
  }
  [[noreturn]] void fail(const pg_result& r) const {
    const char* message = r.raw() ? PQresultErrorMessage(r.raw()) : PQerrorMessage(conn_);
    throw std::runtime_error(std::string("postgresql: ") + message);
  }
  static bool succeeded(const pg_result& r) {
    const ExecStatusType status = PQresultStatus(r.raw());
    return status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK;
  }

  PGconn* conn_;
  bool in_transaction_ = false;
};

}  // namespace detail

namespace {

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
    "  PRIMARY KEY (id, seq));"};

// The key of the advisory lock that start-up migrations take.
constexpr const char* migration_lock = "SELECT pg_advisory_xact_lock(7316021)";

std::string number(std::int64_t n) { return std::to_string(n); }

}  // namespace

postgres_store::postgres_store(const std::string& url)
    : connection_(std::make_unique<pg_connection>(url)),
      ids_(std::make_unique<detail::id_generator>()) {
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
  pg_connection& c = connection();
  reserve(text.size() + (summary_text ? summary_text->size() : 0));
  std::string id = ids_->next(kind);
  const char* insert =
      "INSERT INTO resources(kind, id, body, status, summary) VALUES($1, $2, $3, $4, $5)";
  if (when == durability::at_commit) {
    c.exec(insert, {kind, id, text, status_of(body), summary_text});
    return id;
  }
  // A commit without synchronous_commit does not wait for the WAL's flush;
  // the next commit that does flushes this one's record with its own.
  c.transaction([&] {
    c.exec("SET LOCAL synchronous_commit = off");
    c.exec(insert, {kind, id, text, status_of(body), summary_text});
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
    return erased.affected() > 0;
  });
}

store::status_change postgres_store::set_status_where(const std::string& kind,
                                                      const std::string& from,
                                                      const std::string& to,
                                                      const std::string& detail) {
  const std::lock_guard lock(mutex_);
  pg_connection& c = connection();
  return c.transaction([&] {
    status_change out;
    const pg_result rows = c.exec(
        "SELECT id, body FROM resources WHERE kind = $1 AND status = $2 FOR UPDATE", {kind, from});
    for (int i = 0; i < rows.rows(); ++i) {
      const std::string id = rows.text(i, 0);
      nlohmann::json body = nlohmann::json::parse(rows.text(i, 1), nullptr, false);
      if (!body.is_object()) {
        // unreadable: its column changes, so that it is not read again
        out.unreadable.push_back(id);
        c.exec("UPDATE resources SET status = $1 WHERE id = $2", {to, id});
        continue;
      }
      body["status"] = to;
      body["detail"] = detail;
      c.exec("UPDATE resources SET body = $1, status = $2 WHERE id = $3", {body.dump(), to, id});
      ++out.changed;
    }
    return out;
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
