#include "stream_connection.hpp"

#include <algorithm>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <chrono>

#include "formation/api/json_codec.hpp"
#include "formation/api/problem.hpp"

namespace formation::server {

// The caller has counted it (admission::try_open_stream). A frame joins the queue
// while less than half the stream's frame budget waits there, so that at a
// finite speed a slow reader's frames are dropped there before the pacer's
// window holds the producer.
stream_connection::stream_connection(connection_stream&& stream, server_state& state)
    : state_(state),
      ws_(std::move(stream)),
      frames_(queue_capacity, std::max<std::size_t>(1, state.config.max_stream_frame_bytes / 2)) {}

stream_connection::~stream_connection() {
  if (pacer_) pacer_->stop();
  state_.service.admission().stream_closed();
}

void stream_connection::accept(const http::request<http::string_body>& upgrade,
                               const std::string& subprotocol) {
  websocket::stream_base::timeout timeouts{};
  timeouts.handshake_timeout = state_.config.read_timeout;
  // Beast pings after half of this with nothing received, and gives up on
  // a peer that does not answer by the end of it.
  timeouts.idle_timeout = state_.config.stream_idle_timeout;
  timeouts.keep_alive_pings = true;
  ws_.set_option(timeouts);
  ws_.read_message_max(state_.config.max_stream_message_bytes);
  // A small kernel send buffer: frames wait in the newest-wins queue, not in
  // megabytes of socket buffer that a slow reader would see minutes late.
  beast::error_code ignored;
  ws_.next_layer().socket().set_option(boost::asio::socket_base::send_buffer_size(static_cast<int>(
                                           state_.config.stream_send_buffer_bytes)),
                                       ignored);
  ws_.set_option(
      websocket::stream_base::decorator([subprotocol](websocket::response_type& response) {
        response.set(http::field::server, "formation-server");
        if (!subprotocol.empty()) response.set(http::field::sec_websocket_protocol, subprotocol);
      }));
  state_.add_session(shared_from_this());
  ws_.async_accept(upgrade, [self = shared_from_this()](beast::error_code ec) {
    if (ec) return;  // the handshake failed or timed out: the connection ends here
    self->accepted_ = true;
    if (self->shutting_down_) {
      self->close_code_ = websocket::close_code::going_away;
      return self->write_next();
    }
    self->open();
    self->read();
  });
}

void stream_connection::stop() {
  boost::asio::post(ws_.get_executor(), [self = shared_from_this()] {
    self->shutting_down_ = true;
    if (self->pacer_) {
      self->pacer_->stop();  // its last message closes with 1001
    } else if (!self->closing()) {
      self->close_code_ = websocket::close_code::going_away;
      self->write_next();
    }
  });
}

void stream_connection::read() {
  ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
    self->on_read(ec);
  });
}

void stream_connection::on_read(beast::error_code ec) {
  if (ec) {
    // Closed by the peer or by us, reset, timed out, or a message over the
    // limit (Beast has then sent close 1009 itself): the stream is over.
    if (pacer_) pacer_->stop();
    close_sent_ = true;
    clear_start_deadline();  // nothing to wait for
    return;
  }
  std::string data = beast::buffers_to_string(buffer_.data());
  buffer_.consume(buffer_.size());
  if (!closing()) {
    if (ws_.got_text()) {
      on_text(data);
    } else {
      on_binary(data);
    }
  }
  read();  // until the peer's close (or an error) ends the loop
}

void stream_connection::on_binary(const std::string&) {
  fail(api::bad_request("this stream accepts text messages only"),
       websocket::close_code::unknown_data);
}

void stream_connection::stamp_dropped(frame&, long) {}

websocket::close_code stream_connection::close_code_of(const api::stream::ending& e) {
  if (e.internal_error) return websocket::close_code::internal_error;
  return e.message.at("type") == "error" ? websocket::close_code::policy_error
                                         : websocket::close_code::normal;
}

// Replies wait in a queue bounded in bytes (--max-stream-replies): a client
// that sends requests but does not read the answers is closed with 1008 once
// it is full, and what it did not read is dropped.
void stream_connection::send_now(message m) {
  if (closing()) return;
  if (now_bytes_ + m.data.size() > state_.config.max_stream_reply_bytes) {
    return abandon_unread_replies();
  }
  now_bytes_ += m.data.size();
  now_.push_back(std::move(m));
  write_next();
}

// The peer is not reading: a close frame would only wait behind what it
// does not read, so the socket is closed at once.
void stream_connection::abandon_unread_replies() {
  if (pacer_) pacer_->stop();
  now_.clear();
  now_bytes_ = 0;
  last_.reset();
  close_code_ = websocket::close_code::policy_error;
  close_sent_ = true;
  beast::error_code ignored;
  beast::get_lowest_layer(ws_).socket().shutdown(tcp::socket::shutdown_both, ignored);
  beast::get_lowest_layer(ws_).socket().close(ignored);
}

void stream_connection::send_last(message m, websocket::close_code code) {
  if (closing()) return;
  last_ = std::move(m);
  close_code_ = shutting_down_ ? websocket::close_code::going_away : code;
  write_next();
}

void stream_connection::fail(const api::api_error& problem, websocket::close_code code,
                             std::string reason) {
  if (closing()) return;
  if (pacer_) pacer_->stop();
  clear_start_deadline();
  std::string text = error_text(problem);
  now_bytes_ += text.size();
  now_.push_back({std::move(text)});
  close_code_ = code;
  close_reason_ = std::move(reason);
  write_next();
}

// The frame windows of api::stream::pacer, in bytes, from
// --max-stream-frame-bytes: all of it at a finite speed, a quarter at speed
// "max" (below the queue's half, so that the reader's pace holds the
// producer before anything is dropped).
std::shared_ptr<api::stream::pacer> stream_connection::producing(
    api::stream::pacer::settings pacing) {
  const std::size_t budget = state_.config.max_stream_frame_bytes;
  pacing.paced_window_bytes = std::max<std::size_t>(1, budget);
  pacing.window_bytes = std::max<std::size_t>(1, budget / 4);
  pacer_ = std::make_shared<api::stream::pacer>(pacing);
  clear_start_deadline();
  if (shutting_down_) pacer_->stop();
  return pacer_;
}

// The timer holds the connection weakly: a client that leaves before it
// fires frees its slot at once.
void stream_connection::expect_start(const std::string& what) {
  start_deadline_.emplace(ws_.get_executor());
  start_deadline_->expires_after(state_.config.stream_start_timeout);
  std::weak_ptr<stream_connection> weak = shared_from_this();
  start_deadline_->async_wait([weak, what](beast::error_code ec) {
    const auto self = weak.lock();
    if (ec || !self || !self->start_deadline_ || self->pacer_ || self->closing()) return;
    const double seconds =
        std::chrono::duration<double>(self->state_.config.stream_start_timeout).count();
    const std::string reason = "no " + what + " within " + api::json(seconds).dump() + " s";
    const api::api_error problem(408, "start-timeout", "Request Timeout",
                                 reason + " of the upgrade (--stream-start-timeout)");
    self->fail(problem, websocket::close_code::policy_error, reason);
  });
}

void stream_connection::clear_start_deadline() {
  if (!start_deadline_) return;
  start_deadline_->cancel();
  start_deadline_.reset();
}

// A frame weighs the bytes of its messages in the pacer's windows and the
// queue's bound.
void stream_connection::hand(const std::weak_ptr<stream_connection>& to, frame f) {
  const std::shared_ptr<stream_connection> self = to.lock();
  if (!self || f.empty()) return;  // gone: the producer stops on its next turn
  std::size_t bytes = 0;
  for (const message& m : f) bytes += m.data.size();
  self->pacer_->handed(bytes);
  boost::asio::post(self->ws_.get_executor(), [self, f = std::move(f), bytes]() mutable {
    if (self->closing() && !self->last_) {
      self->pacer_->done(1, bytes);
      return;
    }
    const auto dropped = self->frames_.push(std::move(f), bytes);
    if (dropped) {  // the oldest waiting frames made room
      self->pacer_->done(dropped.frames, dropped.bytes);
      for (long k = 0; k < dropped.frames; ++k) self->state_.service.metrics().frame_dropped();
    }
    self->write_next();
  });
}

void stream_connection::write_next() {
  if (write_in_flight_ || close_sent_ || !accepted_) return;
  if (!writing_frame_) {
    writing_.clear();
    writing_index_ = 0;
    if (!now_.empty()) {
      now_bytes_ -= now_.front().data.size();
      writing_.push_back(std::move(now_.front()));
      now_.pop_front();
    } else if (!(close_code_ && !last_) && frames_.size() > 0) {
      auto taken = frames_.take();
      if (taken->dropped_before > 0) stamp_dropped(taken->frame, taken->dropped_before);
      writing_ = std::move(taken->frame);
      writing_bytes_ = taken->bytes;
      writing_frame_ = true;
    } else if (last_) {
      writing_.push_back(std::move(*last_));
      last_.reset();
    } else if (close_code_) {
      close_sent_ = true;
      websocket::close_reason reason(*close_code_);
      reason.reason = close_reason_;
      ws_.async_close(reason, [self = shared_from_this()](beast::error_code) {});
      return;
    } else {
      return;
    }
  }
  write_in_flight_ = true;
  const message& m = writing_[writing_index_];
  ws_.binary(m.binary);
  ws_.async_write(
      boost::asio::buffer(m.data),
      [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_write(ec); });
}

void stream_connection::on_write(beast::error_code ec) {
  write_in_flight_ = false;
  if (ec) {  // the peer is gone; the read loop ends too
    if (pacer_) pacer_->stop();
    close_sent_ = true;
    return;
  }
  if (writing_frame_ && ++writing_index_ == writing_.size()) {
    writing_frame_ = false;
    pacer_->done(1, writing_bytes_);
    state_.service.metrics().frame_sent();
  } else if (!writing_frame_) {
    writing_.clear();
  }
  write_next();
}

}  // namespace formation::server
