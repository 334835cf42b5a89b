#pragma once
// Internal: one HTTP connection. Every handler runs on the connection's
// strand; at most one request is in flight (no pipelining), so the write
// queue is bounded by one response.
#include <atomic>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <memory>
#include <optional>

#include "connection_stream.hpp"
#include "formation/api/stream_upgrade.hpp"
#include "server_state.hpp"

namespace formation::server {

namespace beast = boost::beast;
namespace http = beast::http;
using tcp = boost::asio::ip::tcp;

class http_session : public std::enable_shared_from_this<http_session>, public stoppable {
 public:
  // `slot` counts the connection against --max-connections while it lives
  // (handed to the stream on an upgrade).
  http_session(connection_socket&& socket, server_state& state, std::shared_ptr<void> slot);
  void start();
  // From any thread: close now if idle, after the current response if busy.
  void stop() override;
  // From any thread: the computation of the request in flight (if any) is
  // told to stop, and the connection closes (the shutdown's grace is over).
  void abandon() override;

 private:
  void read_header();
  void on_header(beast::error_code ec);
  void read_body();
  void on_body(beast::error_code ec);
  bool admit();
  void answer();
  [[nodiscard]] bool is_open_path(std::string_view path) const;
  void answer_preflight(const http::request<http::string_body>& request);
  [[nodiscard]] api::response handle_safely(const api::request& call) const noexcept;
  void watch_for_disconnect();
  bool upgrade_stream(http::request<http::string_body>& request, const api::request& call,
                      const api::route& route);
  std::shared_ptr<void> hand_over_to_stream();
  void check_foxglove_start(http::request<http::string_body> request,
                            api::stream::foxglove_upgrade source);
  void open_foxglove(const http::request<http::string_body>& request,
                     api::stream::foxglove_upgrade source);
  void reject(int status, const std::string& slug, const std::string& title,
              const std::string& detail,
              std::vector<std::pair<std::string, std::string>> extra = {}, bool keep_alive = false);
  // The API's response, its body held or in pieces (pieces_writer.hpp).
  void respond(api::response r, const std::string& route, unsigned version, bool keep_alive,
               bool head);
  void send(http::response<http::string_body> response, const std::string& route);
  void answered(int status, const std::string& route);
  bool hold_body();
  [[nodiscard]] std::string over_buffered(std::size_t bytes) const;
  void on_write(bool close, beast::error_code ec);
  void close();

  connection_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  server_state& state_;
  bool busy_ = false;     // a request is being read, answered or written
  bool closing_ = false;  // close once the current response is written
  std::shared_ptr<http::response<http::string_body>> response_;
  std::shared_ptr<http::response<http::empty_body>> continue_;
  std::chrono::steady_clock::time_point started_;
  std::string method_;
  std::string target_;         // as logged: token= redacted
  std::string route_target_;   // origin form, what the API routes
  std::string route_pattern_;  // the route table's pattern of the request: its metrics label
  std::string peer_;           // the socket's peer address
  std::string client_;         // the peer, or whom a trusted proxy forwarded for
  std::shared_ptr<void> connection_slot_;
  // What this connection holds of --max-buffered-bytes: the request body
  // until it is answered, the response until it is written.
  std::shared_ptr<void> body_hold_;
  std::shared_ptr<void> response_hold_;
  // Responses up to this size are not counted (at most this much a
  // connection: --max-connections × 64 KiB); a trajectory sent in pieces
  // counts as its largest piece (a chunk's column or CSV, trajectory_store.hpp).
  static constexpr std::size_t unbuffered_response_bytes = 64 << 10;
  static constexpr std::size_t max_piece_bytes = 4 << 20;
  // Set when the client goes away while its request computes (the API's
  // handlers stop at their next check); null while no computation runs.
  std::shared_ptr<std::atomic<bool>> abandoned_;
};

}  // namespace formation::server
