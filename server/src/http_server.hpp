#pragma once
// The Boost.Beast HTTP transport: accepts connections, reads requests with
// size limits and timeouts, answers the instant routes (health, metrics, the
// OpenAPI document) on the socket thread and hands every other request to
// the API on a worker pool, writes the answer back on the connection's strand.
// stop() is graceful: no new connections, in-flight requests are answered,
// idle keep-alive connections are closed.
#include <functional>
#include <memory>

#include "formation/api/service.hpp"
#include "server_config.hpp"

namespace formation::server {

// One line per request, for the access log.
struct request_record {
  std::string client;  // the peer's address, or the one a trusted proxy forwarded for
  std::string method;
  std::string target;  // with any token= value redacted
  int status = 0;
  double seconds = 0.0;
};

class http_server {
 public:
  http_server(api::service& service, const server_config& config,
              std::function<void(const request_record&)> access_log = {});
  ~http_server();
  http_server(const http_server&) = delete;
  http_server& operator=(const http_server&) = delete;

  // Binds and listens; returns the bound port (the chosen one for port 0).
  unsigned short start();
  // Runs the socket threads until stop() has drained every connection.
  void run();
  // Thread-safe; also what SIGTERM/SIGINT call.
  void stop();
  // Thread-safe: every connection's computation in flight is told to stop
  // and the connection closes (after the shutdown's grace).
  void cancel_in_flight();
  // Waits for the requests still computing on the worker pools (after run()).
  void join();
  // Where failures that no client is told of go (a failed accept, a handler
  // that threw); set before start().
  void set_error_log(std::function<void(const std::string&)> log);

 private:
  struct impl;
  std::unique_ptr<impl> impl_;
};

}  // namespace formation::server
