#include "stream_connection.hpp"

#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>

#include "formation/api/problem.hpp"

namespace formation::server {

stream_connection::stream_connection(beast::tcp_stream&& stream, server_state& state)
    : state_(state), ws_(std::move(stream)) {}  // the caller has counted it (try_open_stream)

stream_connection::~stream_connection() {
  if (pacer_) pacer_->stop();
  state_.service.metrics().stream_closed();
}

void stream_connection::accept(http::request<http::string_body> upgrade, std::string subprotocol) {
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
  ws_.next_layer().socket().set_option(
      boost::asio::socket_base::send_buffer_size(
          static_cast<int>(state_.config.stream_send_buffer_bytes)),
      ignored);
  ws_.set_option(websocket::stream_base::decorator(
      [subprotocol](websocket::response_type& response) {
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
  fail(api::problem_response(api::bad_request("this stream accepts text messages only")).body,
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

void stream_connection::fail(const std::string& problem_json, websocket::close_code code) {
  if (closing()) return;
  if (pacer_) pacer_->stop();
  std::string text = error_text(problem_json);
  now_bytes_ += text.size();
  now_.push_back({std::move(text)});
  close_code_ = code;
  write_next();
}

void stream_connection::producing(std::shared_ptr<api::stream::pacer> clock) {
  pacer_ = std::move(clock);
  if (shutting_down_) pacer_->stop();
}

void stream_connection::hand(const std::weak_ptr<stream_connection>& to, frame f) {
  const std::shared_ptr<stream_connection> self = to.lock();
  if (!self || f.empty()) return;  // gone: the producer stops on its next turn
  self->pacer_->handed();
  boost::asio::post(self->ws_.get_executor(), [self, f = std::move(f)]() mutable {
    if (self->closing() && !self->last_) {
      self->pacer_->done();
      return;
    }
    if (self->frames_.push(std::move(f))) {  // the oldest waiting frame made room
      self->pacer_->done();
      self->state_.service.metrics().frame_dropped();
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
      writing_frame_ = true;
    } else if (last_) {
      writing_.push_back(std::move(*last_));
      last_.reset();
    } else if (close_code_) {
      close_sent_ = true;
      ws_.async_close(websocket::close_reason(*close_code_),
                      [self = shared_from_this()](beast::error_code) {});
      return;
    } else {
      return;
    }
  }
  write_in_flight_ = true;
  const message& m = writing_[writing_index_];
  ws_.binary(m.binary);
  ws_.async_write(boost::asio::buffer(m.data),
                  [self = shared_from_this()](beast::error_code ec, std::size_t) {
                    self->on_write(ec);
                  });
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
    pacer_->done();
    state_.service.metrics().frame_sent();
  } else if (!writing_frame_) {
    writing_.clear();
  }
  write_next();
}

}  // namespace formation::server
