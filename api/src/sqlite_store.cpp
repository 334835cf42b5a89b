#include "formation/api/sqlite_store.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <iterator>
#include <stdexcept>

#include "sqlite_statement.hpp"
#include "store_rows.hpp"

namespace formation::api {
namespace {

// The inner text of a JSON array: "[1,2]" → "1,2".
std::string inner_text(const nlohmann::json& array) {
  const std::string text = array.dump();
  return text.size() >= 2 ? text.substr(1, text.size() - 2) : std::string();
}

using detail::statement;
using detail::status_of;

}  // namespace

sqlite_store::sqlite_store(const std::string& path)
    : ids_(std::make_unique<detail::id_generator>()) {
  if (sqlite3_open_v2(path.c_str(), &db_,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    const std::string message = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    throw std::runtime_error("cannot open the database " + path + ": " + message);
  }
  // The destructor does not run for a constructor that throws: close here.
  try {
    open_schema();
  } catch (...) {
    sqlite3_close(db_);
    throw;
  }
}

// Settings, then the schema created or migrated to schema_version.
void sqlite_store::open_schema() {
  sqlite3_busy_timeout(db_, 5000);
  execute("PRAGMA journal_mode=WAL");
  execute("PRAGMA synchronous=FULL");
  const std::int64_t found = [this] {
    statement version(db_, "PRAGMA user_version");
    version.step();
    return version.integer(0);
  }();  // finalized: an open statement would lock the tables that migrations drop
  if (found > schema_version) {
    throw std::runtime_error("the database has schema version " + std::to_string(found) +
                             ", newer than this server's " + std::to_string(schema_version));
  }
  if (found < 1) {
    execute(
        "BEGIN;"
        "CREATE TABLE IF NOT EXISTS resources ("
        "  seq INTEGER PRIMARY KEY AUTOINCREMENT,"
        "  kind TEXT NOT NULL, id TEXT NOT NULL UNIQUE, body TEXT NOT NULL);"
        "CREATE INDEX IF NOT EXISTS resources_by_kind ON resources(kind, seq);"
        "CREATE TABLE IF NOT EXISTS blobs (id TEXT PRIMARY KEY, data BLOB NOT NULL);"
        "PRAGMA user_version = 1;"
        "COMMIT;");
  }
  if (found < 2) migrate_to_status_column();
  if (found < 3) migrate_to_trajectory_chunks();
  if (found < 4) {  // run leases (sqlite_store_leases.cpp), sweeps (sqlite_store_sweeps.cpp)
    execute(
        "BEGIN;"
        "CREATE TABLE run_leases ("
        "  id TEXT PRIMARY KEY, owner TEXT NOT NULL, expires_ms INTEGER NOT NULL,"
        "  progress REAL NOT NULL DEFAULT 0, cancel_requested INTEGER NOT NULL DEFAULT 0);"
        "CREATE TABLE sweep_runs ("
        "  seq INTEGER PRIMARY KEY AUTOINCREMENT,"
        "  sweep_id TEXT NOT NULL, run_index INTEGER NOT NULL,"
        "  state TEXT NOT NULL DEFAULT 'queued',"
        "  owner TEXT, expires_ms INTEGER, attempt INTEGER NOT NULL DEFAULT 0, result TEXT,"
        "  UNIQUE (sweep_id, run_index));"
        "CREATE INDEX sweep_runs_open ON sweep_runs(seq) WHERE state IN ('queued', 'claimed');"
        "PRAGMA user_version = 4;"
        "COMMIT;");
  }
}

// Schema 2: resources.status mirrors a document's "status". Filled from the
// documents in C++ (an unreadable one keeps NULL), in one transaction.
void sqlite_store::migrate_to_status_column() {
  execute(
      "BEGIN;"
      "ALTER TABLE resources ADD COLUMN status TEXT;"
      "CREATE INDEX resources_by_status ON resources(kind, status);"
      "CREATE TABLE write_probe (id INTEGER PRIMARY KEY, at INTEGER NOT NULL);");
  try {
    std::vector<std::pair<std::string, std::string>> found;
    {
      statement select(db_, "SELECT id, body FROM resources");
      while (select.step()) {
        const nlohmann::json body = nlohmann::json::parse(select.text(1), nullptr, false);
        if (body.is_discarded()) continue;
        if (const auto status = status_of(body)) found.emplace_back(select.text(0), *status);
      }
    }
    for (const auto& [id, status] : found) {
      statement update(db_, "UPDATE resources SET status = ? WHERE id = ?");
      update.bind(1, status).bind(2, id);
      update.step();
    }
    execute("PRAGMA user_version = 2; COMMIT;");
  } catch (...) {
    execute("ROLLBACK;");
    throw;
  }
}

// Schema 3: listings read a summary column; trajectories move from one
// text each (blobs) to chunks, each old one becoming a single chunk. One
// that cannot be read is dropped with the blobs table: nothing could read it.
void sqlite_store::migrate_to_trajectory_chunks() {
  execute(
      "BEGIN;"
      "ALTER TABLE resources ADD COLUMN summary TEXT;"
      "CREATE TABLE trajectory_chunks ("
      "  id TEXT NOT NULL, seq INTEGER NOT NULL,"
      "  t TEXT NOT NULL, z TEXT NOT NULL, xi TEXT NOT NULL, velocity TEXT NOT NULL,"
      "  error TEXT NOT NULL, min_distance TEXT NOT NULL,"
      "  UNIQUE (id, seq));");
  try {
    std::vector<std::string> ids;
    {
      statement select(db_, "SELECT id FROM blobs");
      while (select.step()) ids.push_back(select.text(0));
    }
    for (const std::string& id : ids) {
      statement select(db_, "SELECT data FROM blobs WHERE id = ?");
      select.bind(1, id);
      if (!select.step()) continue;
      const nlohmann::json old = nlohmann::json::parse(select.text(0), nullptr, false);
      const char* columns[] = {"t", "z", "xi", "error", "min_distance"};
      if (!old.is_object() || !std::all_of(std::begin(columns), std::end(columns),
                                           [&](const char* c) { return old.contains(c); })) {
        continue;
      }
      const trajectory_chunk chunk{
          inner_text(old["t"]),     inner_text(old["z"]),
          inner_text(old["xi"]),    inner_text(old.value("velocity", nlohmann::json::array())),
          inner_text(old["error"]), inner_text(old["min_distance"])};
      insert_chunk(id, 0, chunk);
    }
    execute("DROP TABLE blobs; PRAGMA user_version = 3; COMMIT;");
  } catch (...) {
    execute("ROLLBACK;");
    throw;
  }
}

sqlite_store::~sqlite_store() { sqlite3_close(db_); }

void sqlite_store::execute(const char* sql) {
  char* error = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &error) != SQLITE_OK) {
    const std::string message = error ? error : "unknown error";
    sqlite3_free(error);
    throw std::runtime_error("sqlite: " + message);
  }
}

// Ends an open transaction without a word: SQLite may have rolled it back
// already (on a full disk, for one), and the caller rethrows the error.
void sqlite_store::rollback() noexcept {
  if (!sqlite3_get_autocommit(db_)) sqlite3_exec(db_, "ROLLBACK;", nullptr, nullptr, nullptr);
}

std::string sqlite_store::create(const std::string& kind, const nlohmann::json& body,
                                 const std::optional<nlohmann::json>& summary, durability when) {
  const std::string text = body.dump();
  const std::optional<std::string> summary_text =
      summary ? std::optional<std::string>(summary->dump()) : std::nullopt;
  const std::lock_guard lock(mutex_);
  return insert_document_locked(kind, text, status_of(body), summary_text, when, nullptr);
}

std::string sqlite_store::create_run(const std::string& kind, const nlohmann::json& body,
                                     const lease& holder) {
  const std::string text = body.dump();
  const std::lock_guard lock(mutex_);
  return insert_document_locked(kind, text, status_of(body), std::nullopt,
                                durability::with_next_sync, &holder);
}

// In WAL mode a commit at synchronous=NORMAL does not wait for the disk;
// the next one at FULL syncs the log, this commit's pages with it.
std::string sqlite_store::insert_document_locked(const std::string& kind, const std::string& text,
                                                 const std::optional<std::string>& status,
                                                 const std::optional<std::string>& summary,
                                                 durability when, const lease* holder) {
  reserve_locked(text.size() + (summary ? summary->size() : 0));
  std::string id = ids_->next(kind);
  if (when == durability::with_next_sync) execute("PRAGMA synchronous=NORMAL");
  try {
    execute("BEGIN IMMEDIATE;");
    {
      statement insert(
          db_, "INSERT INTO resources(kind, id, body, status, summary) VALUES(?, ?, ?, ?, ?)");
      insert.bind(1, kind).bind(2, id).bind_unowned(3, text).bind(4, status).bind(5, summary);
      insert.step();
    }  // finalized before the commit
    if (holder != nullptr) take_lease_locked(id, *holder);
    execute("COMMIT;");
  } catch (...) {
    rollback();
    if (when == durability::with_next_sync) execute("PRAGMA synchronous=FULL");
    throw;
  }
  if (when == durability::with_next_sync) execute("PRAGMA synchronous=FULL");
  return id;
}

// A commit at synchronous=FULL syncs the whole log, every earlier commit's
// pages with its own.
void sqlite_store::sync() {
  const std::lock_guard lock(mutex_);
  write_probe_locked();
}

void sqlite_store::write_probe_locked() {
  statement write(db_, "INSERT OR REPLACE INTO write_probe(id, at) VALUES(1, ?)");
  write.bind(1, static_cast<std::int64_t>(++probes_));
  write.step();
}

void sqlite_store::update_body_locked(const std::string& kind, const std::string& id,
                                      const nlohmann::json& body) {
  statement update(db_, "UPDATE resources SET body = ?, status = ? WHERE kind = ? AND id = ?");
  update.bind(1, body.dump()).bind(2, status_of(body)).bind(3, kind).bind(4, id);
  update.step();
}

void sqlite_store::replace(const std::string& kind, const std::string& id,
                           const nlohmann::json& body) {
  const std::lock_guard lock(mutex_);
  update_body_locked(kind, id, body);
}

std::optional<std::string> sqlite_store::get_text(const std::string& kind, const std::string& id) {
  const std::lock_guard lock(mutex_);
  statement select(db_, "SELECT body FROM resources WHERE kind = ? AND id = ?");
  select.bind(1, kind).bind(2, id);
  if (!select.step()) return std::nullopt;
  return select.text(0);
}

// The document and its trajectory go together or not at all.
bool sqlite_store::remove(const std::string& kind, const std::string& id) {
  const std::lock_guard lock(mutex_);
  execute("BEGIN;");
  try {
    bool removed = false;
    {
      statement erase(db_, "DELETE FROM resources WHERE kind = ? AND id = ?");
      erase.bind(1, kind).bind(2, id);
      erase.step();
      removed = sqlite3_changes(db_) > 0;
      statement chunks(db_, "DELETE FROM trajectory_chunks WHERE id = ?");
      chunks.bind(1, id);
      chunks.step();
      statement leases(db_, "DELETE FROM run_leases WHERE id = ?");
      leases.bind(1, id);
      leases.step();
      statement sweep_runs(db_, "DELETE FROM sweep_runs WHERE sweep_id = ?");
      sweep_runs.bind(1, id);
      sweep_runs.step();
    }  // finalized before the commit
    execute("COMMIT;");
    return removed;
  } catch (...) {
    rollback();
    throw;
  }
}

store::page sqlite_store::list(const std::string& kind, int limit, const std::string& after) {
  const std::lock_guard lock(mutex_);
  std::int64_t from = 0;
  if (!after.empty()) {
    statement cursor(db_, "SELECT seq FROM resources WHERE kind = ? AND id = ?");
    cursor.bind(1, kind).bind(2, after);
    if (cursor.step()) from = cursor.integer(0);
  }
  statement select(
      db_,
      "SELECT id, summary FROM resources WHERE kind = ? AND seq > ? AND summary IS NOT NULL "
      "ORDER BY seq "
      "LIMIT ?");
  select.bind(1, kind).bind(2, from).bind(3, static_cast<std::int64_t>(limit) + 1);
  page out;
  while (select.step()) {
    if (static_cast<int>(out.items.size()) == limit) {
      out.next = out.items.back().first;
      break;
    }
    nlohmann::json summary = nlohmann::json::parse(select.text(1), nullptr, false);
    if (summary.is_discarded()) continue;  // none, or unreadable: left out of listings
    out.items.emplace_back(select.text(0), std::move(summary));
  }
  return out;
}

std::optional<std::string> sqlite_store::probe_write() {
  const std::lock_guard lock(mutex_);
  try {
    write_probe_locked();
    return std::nullopt;
  } catch (const std::exception& e) {
    return std::string(e.what());
  }
}

std::vector<std::string> sqlite_store::ids(const std::string& kind, int limit) {
  const std::lock_guard lock(mutex_);
  statement select(db_, "SELECT id FROM resources WHERE kind = ? ORDER BY seq LIMIT ?");
  select.bind(1, kind).bind(2, static_cast<std::int64_t>(limit));
  std::vector<std::string> out;
  while (select.step()) out.push_back(select.text(0));
  return out;
}

std::vector<std::string> sqlite_store::fill_summaries(const std::string& kind,
                                                      const document_fn& summarize) {
  const std::lock_guard lock(mutex_);
  std::vector<std::string> ids;
  {
    statement select(db_, "SELECT id FROM resources WHERE kind = ? AND summary IS NULL");
    select.bind(1, kind);
    while (select.step()) ids.push_back(select.text(0));
  }
  std::vector<std::string> unreadable;
  for (const std::string& id : ids) {  // one document held at a time
    statement select(db_, "SELECT body FROM resources WHERE id = ?");
    select.bind(1, id);
    if (!select.step()) continue;
    const nlohmann::json body = nlohmann::json::parse(select.text(0), nullptr, false);
    const std::optional<nlohmann::json> summary = body.is_object() ? summarize(body) : std::nullopt;
    if (!summary) {
      unreadable.push_back(id);
      continue;
    }
    statement update(db_, "UPDATE resources SET summary = ? WHERE id = ?");
    update.bind(1, summary->dump()).bind(2, id);
    update.step();
  }
  return unreadable;
}

std::vector<std::string> sqlite_store::upgrade_documents(const std::string& kind,
                                                         const document_fn& upgrade) {
  std::vector<std::string> ids;
  {
    const std::lock_guard lock(mutex_);
    statement select(db_, "SELECT id FROM resources WHERE kind = ? ORDER BY seq");
    select.bind(1, kind);
    while (select.step()) ids.push_back(select.text(0));
  }
  std::vector<std::string> unreadable;
  for (const std::string& id : ids) {
    const std::lock_guard lock(mutex_);
    statement select(db_, "SELECT body FROM resources WHERE id = ?");
    select.bind(1, id);
    if (!select.step()) continue;
    const nlohmann::json body = nlohmann::json::parse(select.text(0), nullptr, false);
    if (!body.is_object()) {
      unreadable.push_back(id);
      continue;
    }
    const std::optional<nlohmann::json> upgraded = upgrade(body);
    if (!upgraded) continue;
    statement update(db_, "UPDATE resources SET body = ? WHERE id = ?");
    update.bind(1, upgraded->dump()).bind(2, id);
    update.step();
  }
  return unreadable;
}

void sqlite_store::insert_chunk(const std::string& id, std::int64_t index,
                                const trajectory_chunk& chunk) {
  statement insert(db_,
                   "INSERT OR REPLACE INTO trajectory_chunks(id, seq, t, z, xi, velocity, error, "
                   "min_distance) VALUES(?, ?, ?, ?, ?, ?, ?, ?)");
  insert.bind(1, id).bind(2, index);
  insert.bind_unowned(3, chunk.t).bind_unowned(4, chunk.z).bind_unowned(5, chunk.xi);
  insert.bind_unowned(6, chunk.velocity).bind_unowned(7, chunk.error);
  insert.bind_unowned(8, chunk.min_distance);
  insert.step();
}

void sqlite_store::put_trajectory_chunk(const std::string& id, std::int64_t index,
                                        const trajectory_chunk& chunk) {
  const std::lock_guard lock(mutex_);
  reserve_locked(chunk.bytes());
  insert_chunk(id, index, chunk);
}

void sqlite_store::replace_with_last_chunk(const std::string& kind, const std::string& id,
                                           const nlohmann::json& body, std::int64_t index,
                                           const trajectory_chunk& chunk) {
  const std::lock_guard lock(mutex_);
  reserve_locked(chunk.bytes());
  execute("BEGIN;");
  try {
    insert_chunk(id, index, chunk);
    update_body_locked(kind, id, body);
    execute("COMMIT;");
  } catch (...) {
    rollback();
    throw;
  }
}

std::optional<trajectory_chunk> sqlite_store::trajectory_chunk_at(const std::string& id,
                                                                  std::int64_t index) {
  const std::lock_guard lock(mutex_);
  statement select(db_,
                   "SELECT t, z, xi, velocity, error, min_distance FROM trajectory_chunks "
                   "WHERE id = ? AND seq = ?");
  select.bind(1, id).bind(2, index);
  if (!select.step()) return std::nullopt;
  return trajectory_chunk{select.text(0), select.text(1), select.text(2),
                          select.text(3), select.text(4), select.text(5)};
}

std::optional<std::string> sqlite_store::trajectory_column_at(const std::string& id,
                                                              std::int64_t index,
                                                              const std::string& column) {
  const char* name = detail::trajectory_column(column);
  if (name == nullptr) throw std::invalid_argument("no trajectory column " + column);
  // The column name is one of six constants, never the caller's text.
  const std::string sql =
      std::string("SELECT ") + name + " FROM trajectory_chunks WHERE id = ? AND seq = ?";
  const std::lock_guard lock(mutex_);
  statement select(db_, sql.c_str());
  select.bind(1, id).bind(2, index);
  if (!select.step()) return std::nullopt;
  return select.text(0);
}

void sqlite_store::remove_trajectory(const std::string& id) {
  const std::lock_guard lock(mutex_);
  statement erase(db_, "DELETE FROM trajectory_chunks WHERE id = ?");
  erase.bind(1, id);
  erase.step();
}

std::int64_t sqlite_store::used_bytes() {
  const std::lock_guard lock(mutex_);
  return used_bytes_locked();
}

// The pages in use (WAL included), documents and indexes alike: what the
// file holds once checkpointed, less its free pages.
std::int64_t sqlite_store::used_bytes_locked() {
  const auto pragma = [this](const char* sql) {
    statement s(db_, sql);
    s.step();
    return s.integer(0);
  };
  return (pragma("PRAGMA page_count") - pragma("PRAGMA freelist_count")) *
         pragma("PRAGMA page_size");
}

void sqlite_store::reserve_locked(std::size_t bytes) {
  if (max_bytes() <= 0) return;
  check_room(used_bytes_locked(), bytes);
}

}  // namespace formation::api
