#pragma once
// Internal: libpq's statements and results for postgres_store, with the
// reconnection and transaction rules its methods rely on.
#include <libpq-fe.h>
#include <poll.h>

#include <cstdint>
#include <cstdlib>
#include <initializer_list>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

// The database's clock in milliseconds since the epoch, for the expiry
// columns of leases and claims; clock_timestamp() moves within a
// transaction, as an expiry must. A macro, to splice into SQL literals.
#define FORMATION_PG_NOW_MS "(extract(epoch from clock_timestamp()) * 1000)::bigint"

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

// An integer as a statement's text parameter.
inline std::string number(std::int64_t n) { return std::to_string(n); }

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

  // Waits up to timeout_ms for a notification on a channel this connection
  // LISTENs to: whether one (or more) came. Throws when the connection is
  // lost.
  bool wait_for_notification(int timeout_ms) {
    pollfd watched{PQsocket(conn_), POLLIN, 0};
    if (watched.fd < 0) throw std::runtime_error("the database is unreachable");
    const int ready = ::poll(&watched, 1, timeout_ms);
    if (ready < 0) return false;  // a signal: the caller waits again
    if (ready > 0 && PQconsumeInput(conn_) == 0) {
      throw std::runtime_error(std::string("postgresql: ") + PQerrorMessage(conn_));
    }
    bool notified = false;
    while (PGnotify* notice = PQnotifies(conn_)) {
      notified = true;
      PQfreemem(notice);
    }
    return notified;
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

}  // namespace formation::api
