#pragma once
// The transport's settings (flags of formation-server; defaults documented
// in server/README.md).
#include <chrono>
#include <cstddef>
#include <string>
#include <vector>

namespace formation::server {

struct server_config {
  std::string host = "127.0.0.1";
  unsigned short port = 8080;  // 0: any free port
  int io_threads = 2;          // threads running the sockets
  int worker_threads = 2;      // threads computing (analyses, stabilizers, simulations)
  int reader_threads = 2;      // threads answering reads (stored documents, files)
  int compute_queue = 16;      // computations waiting for a worker (more: 503)
  std::size_t max_body_bytes = 8 << 20;
  std::size_t max_header_bytes = 16 << 10;
  std::chrono::seconds read_timeout{30};  // to receive a request's body, or write a response
  std::chrono::seconds idle_timeout{60};  // between requests on a kept-alive connection
  // Request bodies (from their Content-Length, or --max-body when chunked)
  // and responses that HTTP connections hold at once, over all of them:
  // past it a request is 503 before its body is read, a response is
  // replaced by a 503 (docs/security.md, "Memory").
  std::size_t max_buffered_bytes = std::size_t{1} << 30;
  // WebSocket streams
  int max_streams = 512;                             // open at once (more: 503)
  std::size_t max_stream_message_bytes = 64 << 10;   // from the client (more: close 1009)
  std::chrono::seconds stream_idle_timeout{30};      // silence (pings unanswered) before closing
  std::size_t stream_send_buffer_bytes = 128 << 10;  // SO_SNDBUF of a stream's socket
  // Replies (and errors) waiting to be written to one stream; more: close 1008.
  std::size_t max_stream_reply_bytes = 1 << 20;
  int max_streams_per_client = 32;  // open at once from one address (more: 503)
  // A stream that has not started a run this long after its upgrade (a
  // start message at /api/v1/stream, a subscribe at /foxglove) is closed
  // with 1008, and its slot freed.
  std::chrono::milliseconds stream_start_timeout{10000};
  // Frame bytes one stream may have outstanding (handed by its producer, not
  // yet written or dropped) at a finite speed; a quarter of it at speed
  // "max", half of it waiting in the connection's queue. One frame always
  // passes, however large.
  std::size_t max_stream_frame_bytes = std::size_t{2} << 20;
  // Connections (HTTP and streams) open at once; more are answered 503 and
  // closed as they are accepted.
  int max_connections = 1024;
  // Access control (docs/security.md).
  std::string auth_token;                    // empty: no authentication
  std::vector<std::string> allow_hosts;      // added to the loopback names and the bound address
  std::vector<std::string> allow_origins;    // cross-origin WebSockets and CORS; "*": any
  std::vector<std::string> trusted_proxies;  // peers whose X-Forwarded-For/-Proto are believed
};

}  // namespace formation::server
