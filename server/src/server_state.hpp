#pragma once
// Internal: what the listener and every session share.
#include <atomic>
#include <boost/asio/thread_pool.hpp>
#include <functional>
#include <memory>
#include <mutex>
#include <vector>

#include "formation/api/service.hpp"
#include "http_server.hpp"

namespace formation::server {

// A connection the server closes when it stops (HTTP session or stream).
class stoppable {
 public:
  virtual ~stoppable() = default;
  virtual void stop() = 0;  // from any thread
};

struct server_state {
  server_state(api::service& s, server_config c, std::function<void(const request_record&)> log)
      : service(s),
        config(c),
        access_log(std::move(log)),
        workers(static_cast<std::size_t>(c.worker_threads)) {}

  api::service& service;
  server_config config;
  std::function<void(const request_record&)> access_log;
  boost::asio::thread_pool workers;  // the API's handlers run here
  std::atomic<bool> stopping{false};

  // Live connections, so that stop() can close them.
  std::mutex sessions_mutex;
  std::vector<std::weak_ptr<stoppable>> sessions;
  void add_session(const std::shared_ptr<stoppable>& s);
  std::vector<std::shared_ptr<stoppable>> live_sessions();
};

}  // namespace formation::server
