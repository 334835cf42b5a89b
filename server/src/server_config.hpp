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
  // WebSocket streams
  int max_streams = 512;                          // open at once (more: 503)
  std::size_t max_stream_message_bytes = 64 << 10;  // from the client (more: close 1009)
  std::chrono::seconds stream_idle_timeout{30};   // silence (pings unanswered) before closing
  std::size_t stream_send_buffer_bytes = 128 << 10;  // SO_SNDBUF of a stream's socket
};

}  // namespace formation::server
