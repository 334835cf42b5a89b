#pragma once
// Internal: the stream every connection reads and writes, HTTP or WebSocket.
// Each socket thread runs an io_context of its own, and all the handlers of
// a connection run on the one thread of its context: that thread is the
// connection's strand (Asio's implicit strand). So there is no strand object
// to lock per handler, and the executor is named by its type instead of
// being type-erased; on GET /healthz the two together were about a tenth of
// the throughput (docs/performance.md).
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core/tcp_stream.hpp>

namespace formation::server {

using connection_executor = boost::asio::io_context::executor_type;
using connection_stream = boost::beast::basic_stream<boost::asio::ip::tcp, connection_executor>;
using connection_socket = connection_stream::socket_type;

}  // namespace formation::server
