#pragma once
// The transport's settings (flags of formation-server; defaults documented
// in server/README.md).
#include <chrono>
#include <cstddef>
#include <string>

namespace formation::server {

struct server_config {
  std::string host = "127.0.0.1";
  unsigned short port = 8080;  // 0: any free port
  int io_threads = 1;          // threads running the sockets
  int worker_threads = 2;      // threads running the API's handlers
  std::size_t max_body_bytes = 8 << 20;
  std::size_t max_header_bytes = 16 << 10;
  std::chrono::seconds read_timeout{30};  // to receive a request's body, or write a response
  std::chrono::seconds idle_timeout{60};  // between requests on a kept-alive connection
};

}  // namespace formation::server
