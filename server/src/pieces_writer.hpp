#pragma once
// Internal: a response whose body comes a piece at a time
// (api::response::body_pieces, a stored trajectory): the header, then each
// piece, read on the readers' pool (it may wait on the store) and written on
// the connection's strand, one held at a time. HTTP/1.1 gets the chunked
// coding; HTTP/1.0 a body that the close ends. A piece that cannot be read
// ends the connection mid-body (the status has gone already), with a log
// line.
#include <boost/asio/thread_pool.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "connection_stream.hpp"

namespace formation::server {

namespace beast = boost::beast;
namespace http = beast::http;

class pieces_writer : public std::enable_shared_from_this<pieces_writer> {
 public:
  using pieces_fn = std::function<std::optional<std::string>()>;
  // Called on the strand once everything is written, or on a failure:
  // close_after says the connection must close.
  using done_fn = std::function<void(beast::error_code, bool close_after)>;

  struct settings {
    boost::asio::thread_pool& readers;
    std::chrono::seconds write_timeout;
    std::function<void(const std::string&)> log_error;
  };

  // `header` is complete but for its framing, which this sets. A HEAD
  // (`head`) gets the header alone. `stream` must outlive done's call.
  static void start(connection_stream& stream, const settings& s,
                    http::response<http::empty_body> header, pieces_fn pieces, bool head,
                    done_fn done);

  pieces_writer(connection_stream& stream, const settings& s,
                http::response<http::empty_body> header, pieces_fn pieces, done_fn done);

 private:
  void write_header(bool head);
  void read_next();
  void write(std::optional<std::string> piece, bool failed);
  void finish(beast::error_code ec, bool close_after);

  connection_stream& stream_;
  settings settings_;
  http::response<http::empty_body> header_;
  std::optional<http::response_serializer<http::empty_body>> serializer_;
  pieces_fn pieces_;
  done_fn done_;
  std::string piece_;  // the one being written
  bool chunked_ = false;
};

}  // namespace formation::server
