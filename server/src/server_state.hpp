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

class http_session;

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

  // Live sessions, so that stop() can close the idle ones.
  std::mutex sessions_mutex;
  std::vector<std::weak_ptr<http_session>> sessions;
  void add_session(const std::shared_ptr<http_session>& s);
  std::vector<std::shared_ptr<http_session>> live_sessions();
};

}  // namespace formation::server
