#include "pieces_writer.hpp"

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/write.hpp>

namespace formation::server {

void pieces_writer::start(connection_stream& stream, const settings& s,
                          http::response<http::empty_body> header, pieces_fn pieces, bool head,
                          done_fn done) {
  auto writer = std::make_shared<pieces_writer>(stream, s, std::move(header), std::move(pieces),
                                                std::move(done));
  writer->write_header(head);
}

pieces_writer::pieces_writer(connection_stream& stream, const settings& s,
                             http::response<http::empty_body> header, pieces_fn pieces,
                             done_fn done)
    : stream_(stream),
      settings_(s),
      header_(std::move(header)),
      pieces_(std::move(pieces)),
      done_(std::move(done)) {
  chunked_ = header_.version() >= 11;
  if (chunked_) {
    header_.chunked(true);
  } else {
    header_.keep_alive(false);  // the close ends the body
  }
}

void pieces_writer::write_header(bool head) {
  serializer_.emplace(header_);
  stream_.expires_after(settings_.write_timeout);
  http::async_write_header(stream_, *serializer_,
                           [self = shared_from_this(), head](beast::error_code ec, std::size_t) {
                             if (ec) return self->finish(ec, true);
                             if (head) return self->finish({}, !self->header_.keep_alive());
                             self->read_next();
                           });
}

void pieces_writer::read_next() {
  auto guard = boost::asio::make_work_guard(stream_.get_executor());
  boost::asio::post(
      settings_.readers, [self = shared_from_this(), guard = std::move(guard)]() mutable {
        std::optional<std::string> piece;
        bool failed = false;
        try {
          piece = self->pieces_();
        } catch (const std::exception& e) {
          failed = true;
          self->settings_.log_error(std::string("a response body failed midway: ") + e.what());
        }
        boost::asio::post(self->stream_.get_executor(),
                          [self, piece = std::move(piece), failed]() mutable {
                            self->write(std::move(piece), failed);
                          });
        guard.reset();
      });
}

void pieces_writer::write(std::optional<std::string> piece, bool failed) {
  if (failed) return finish({}, true);
  const auto written = [self = shared_from_this()](beast::error_code ec, std::size_t) {
    if (ec) return self->finish(ec, true);
    self->read_next();
  };
  stream_.expires_after(settings_.write_timeout);
  if (!piece) {
    if (!chunked_) return finish({}, true);
    boost::asio::async_write(stream_, http::make_chunk_last(),
                             [self = shared_from_this()](beast::error_code ec, std::size_t) {
                               self->finish(ec, ec || !self->header_.keep_alive());
                             });
    return;
  }
  if (piece->empty()) return read_next();  // an empty chunk would end the body
  piece_ = std::move(*piece);
  if (chunked_) {
    boost::asio::async_write(stream_, http::make_chunk(boost::asio::buffer(piece_)), written);
  } else {
    boost::asio::async_write(stream_, boost::asio::buffer(piece_), written);
  }
}

void pieces_writer::finish(beast::error_code ec, bool close_after) {
  pieces_ = nullptr;
  if (done_) std::exchange(done_, nullptr)(ec, close_after);
}

}  // namespace formation::server
