#pragma once
// Internal: what the listener and every session share.
#include <atomic>
#include <boost/asio/thread_pool.hpp>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "formation/api/service.hpp"
#include "http_server.hpp"
#include "request_gate.hpp"

namespace formation::server {

// A connection the server closes when it stops (HTTP session or stream).
class stoppable {
 public:
  virtual ~stoppable() = default;
  virtual void stop() = 0;  // from any thread
  // From any thread, after the shutdown's grace: whatever still runs for
  // this connection is cancelled.
  virtual void abandon() {}
};

// Counts what a connection holds (a connection, streams from one client)
// for as long as the returned handle lives: copies of it share one count.
class slot_counter {
 public:
  // A handle, or null when `max` are held for key already.
  std::shared_ptr<void> try_take(const std::string& key, int max);
  [[nodiscard]] int held(const std::string& key) const;
  [[nodiscard]] int total() const;

 private:
  struct slot;
  void give_back(const std::string& key);

  mutable std::mutex mutex_;
  std::map<std::string, int> held_;
  int total_ = 0;
};

// Bytes held against one limit, for as long as the returned handle lives.
class byte_budget {
 public:
  explicit byte_budget(std::size_t max) : max_(max) {}
  // A handle, or null when bytes more would pass the limit.
  std::shared_ptr<void> try_take(std::size_t bytes);
  [[nodiscard]] std::size_t held() const noexcept { return held_.load(); }
  [[nodiscard]] std::size_t max() const noexcept { return max_; }

 private:
  std::size_t max_;
  std::atomic<std::size_t> held_{0};
};

struct server_state {
  server_state(api::service& s, server_config c, std::function<void(const request_record&)> log);

  api::service& service;
  server_config config;
  access_policy policy;         // from config and the route table
  slot_counter connections;     // one key: every connection
  slot_counter client_streams;  // by client address
  byte_budget buffered;         // config.max_buffered_bytes
  std::function<void(const request_record&)> access_log;
  std::function<void(const std::string&)> error_log;
  void log_error(const std::string& what) const;
  [[nodiscard]] int compute_capacity() const noexcept;  // running + queued
  boost::asio::thread_pool workers;  // computations (route_cost::compute) run here
  boost::asio::thread_pool readers;  // reads (route_cost::read) run here
  slot_counter computations;         // running or queued for a worker
  std::atomic<bool> stopping{false};

  // Live connections, so that stop() can close them.
  std::mutex sessions_mutex;
  std::vector<std::weak_ptr<stoppable>> sessions;
  void add_session(const std::shared_ptr<stoppable>& s);
  std::vector<std::shared_ptr<stoppable>> live_sessions();
};

}  // namespace formation::server
