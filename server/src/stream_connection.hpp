#pragma once
// Internal: what every WebSocket stream has in common, whatever
// its protocol (JSON at /api/v1/stream and …/{id}/stream, Foxglove at
// /foxglove): the upgrade, the read loop, one write at a time on the
// connection's strand, and the bounded send queue.
//
// A producer (a simulation or a replay on a thread of its own) hands frames
// from its thread; they queue on the strand, newest kept, at most
// `queue_capacity` frames and half of --max-stream-frame-bytes
// (api::frame_queue), and the pacer counts them, and their bytes, until they
// are written or dropped, so a slow reader holds at most that many. Replies
// and errors go before frames; the producer's last message goes after all
// of them, then the close. The producer holds only a weak reference: when
// the client goes, the connection dies at once and the producer stops.
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "connection_stream.hpp"
#include "formation/api/frame_queue.hpp"
#include "formation/api/problem.hpp"
#include "formation/api/stream_pacer.hpp"
#include "formation/api/stream_service.hpp"
#include "server_state.hpp"

namespace formation::server {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = boost::asio::ip::tcp;

class stream_connection : public std::enable_shared_from_this<stream_connection>, public stoppable {
 public:
  struct message {
    std::string data;
    bool binary = false;
  };
  using frame = std::vector<message>;  // what one sample becomes
  static constexpr std::size_t queue_capacity = 8;

  // Made once admission().try_open_stream() has counted it; the destructor
  // uncounts it.
  stream_connection(connection_stream&& stream, server_state& state);
  ~stream_connection() override;
  stream_connection(const stream_connection&) = delete;
  stream_connection& operator=(const stream_connection&) = delete;

  // Completes the upgrade (agreeing to `subprotocol` if not empty), then
  // calls open() on the strand.
  void accept(const http::request<http::string_body>& upgrade, const std::string& subprotocol = {});
  // Server shutdown, any thread: the producer stops, its last message is
  // sent, then close 1001 (at once if nothing is being produced).
  void stop() override;
  // What the connection counts against while it lives (its connection slot,
  // its client's stream slot): released with it.
  void hold(std::shared_ptr<void> slots) { held_ = std::move(slots); }

 protected:
  virtual void open() = 0;
  virtual void on_text(const std::string& text) = 0;
  virtual void on_binary(const std::string& data);  // default: error, close 1003
  // JSON frames say how many frames were dropped before them.
  virtual void stamp_dropped(frame& f, long dropped);
  // The text of an error message (the protocol's own form).
  virtual std::string error_text(const api::api_error& problem) = 0;

  // On the strand.
  void send_now(message m);  // before any frame
  void send_last(message m, websocket::close_code code);
  // `reason` goes in the close frame (at most 123 bytes).
  void fail(const api::api_error& problem, websocket::close_code code, std::string reason = {});
  // A producer is starting, paced by `pacing` within this stream's frame
  // windows (--max-stream-frame-bytes): stop() waits for its last message.
  std::shared_ptr<api::stream::pacer> producing(api::stream::pacer::settings pacing);
  // A stream that must start a run: unless producing() (or
  // clear_start_deadline()) is called within --stream-start-timeout, it
  // fails with an error (the protocol's form) and close 1008. `what` says
  // what starts it ("start message").
  void expect_start(const std::string& what);
  void clear_start_deadline();
  [[nodiscard]] bool closing() const noexcept { return close_code_.has_value(); }

  // How a producer's ending closes: a summary normally, an error with 1008
  // (the request) or 1011 (the server).
  [[nodiscard]] static websocket::close_code close_code_of(const api::stream::ending& e);

  // From the producer's thread.
  static void hand(const std::weak_ptr<stream_connection>& to, frame f);
  template <class F>
  void on_strand(F&& f) {
    boost::asio::post(ws_.get_executor(), std::forward<F>(f));
  }
  // Setup work that may take a while (a stabilizer, a stored trajectory
  // read and parsed) runs on the worker pool, off the socket thread that
  // other streams' frames go through.
  template <class F>
  void off_strand(F&& f) {
    boost::asio::post(state_.workers, std::forward<F>(f));
  }
  [[nodiscard]] auto executor() { return ws_.get_executor(); }

  server_state& state_;
  std::shared_ptr<api::stream::pacer> pacer_;  // set by producing()

 private:
  void read();
  void on_read(beast::error_code ec);
  void write_next();
  void on_write(beast::error_code ec);

  websocket::stream<connection_stream> ws_;
  beast::flat_buffer buffer_;
  bool accepted_ = false;  // the handshake is done
  void abandon_unread_replies();

  std::deque<message> now_;
  std::size_t now_bytes_ = 0;  // of the messages in now_
  api::frame_queue<frame> frames_;
  std::optional<boost::asio::steady_timer> start_deadline_;  // while expect_start() waits
  std::optional<message> last_;
  // the write in flight: a reply, the messages of one frame, or the last
  frame writing_;
  std::size_t writing_index_ = 0;
  std::size_t writing_bytes_ = 0;  // of the frame being written
  bool writing_frame_ = false;
  bool write_in_flight_ = false;
  bool shutting_down_ = false;
  std::optional<websocket::close_code> close_code_;  // close once the writes are done
  std::string close_reason_;
  bool close_sent_ = false;
  std::shared_ptr<void> held_;
};

}  // namespace formation::server
