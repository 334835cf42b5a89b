#include "http_session.hpp"

#include <algorithm>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/post.hpp>
#include <limits>

#include "formation/api/problem.hpp"
#include "formation/api/stream_protocol.hpp"
#include "formation/api/stream_service.hpp"
#include "formation/api/utf8.hpp"
#include "foxglove_stream.hpp"
#include "json_stream.hpp"
#include "pieces_writer.hpp"

namespace formation::server {
namespace {

using clock = std::chrono::steady_clock;

template <class body>
void set_header(http::response<body>& out, const api::response& r) {
  out.set(http::field::server, "formation-server");
  if (!r.content_type.empty()) out.set(http::field::content_type, r.content_type);
  for (const auto& [name, value] : r.headers) out.set(name, value);
}

// A HEAD is answered as its GET would be, without the body (RFC 9110 §9.3.2).
http::response<http::string_body> to_beast(api::response r, unsigned version, bool keep_alive,
                                           bool head = false) {
  http::response<http::string_body> out{static_cast<http::status>(r.status), version};
  set_header(out, r);
  out.body() = std::move(r.body);
  out.keep_alive(keep_alive);
  out.prepare_payload();
  if (head) out.body().clear();  // Content-Length stays the GET's
  // A 304 has no body, and no length (the 200's length is not known here).
  if (out.result() == http::status::not_modified) out.erase(http::field::content_length);
  return out;
}

bool carries_body(http::verb method) {
  return method == http::verb::post || method == http::verb::put;
}

// The address a trusted proxy says it forwarded for: the rightmost entry of
// X-Forwarded-For that is not itself a trusted proxy (entries further left
// are whatever the client wrote).
std::string forwarded_client(const http::request_header<>& h, const std::string& peer,
                             const std::vector<std::string>& trusted) {
  const auto is_trusted = [&](const std::string& a) {
    return std::find(trusted.begin(), trusted.end(), a) != trusted.end();
  };
  if (!is_trusted(peer)) return peer;
  std::vector<std::string> hops;
  for (const auto& f : h) {
    if (!beast::iequals(f.name_string(), "X-Forwarded-For")) continue;
    std::string_view rest = f.value();
    while (!rest.empty()) {
      const std::size_t comma = rest.find(',');
      std::string hop(rest.substr(0, comma));
      std::erase_if(hop, [](char c) { return c == ' ' || c == '\t'; });
      if (!hop.empty()) hops.push_back(std::move(hop));
      if (comma == std::string_view::npos) break;
      rest.remove_prefix(comma + 1);
    }
  }
  for (auto it = hops.rbegin(); it != hops.rend(); ++it) {
    if (!is_trusted(*it)) return *it;
  }
  return peer;
}

}  // namespace

http_session::http_session(connection_socket&& socket, server_state& state,
                           std::shared_ptr<void> slot)
    : stream_(std::move(socket)), state_(state), connection_slot_(std::move(slot)) {
  beast::error_code ec;
  const tcp::endpoint peer = stream_.socket().remote_endpoint(ec);
  peer_ = ec ? std::string("unknown") : peer.address().to_string();
  client_ = peer_;
}

void http_session::start() {
  boost::asio::dispatch(stream_.get_executor(),
                        beast::bind_front_handler(&http_session::read_header, shared_from_this()));
}

void http_session::stop() {
  boost::asio::post(stream_.get_executor(), [self = shared_from_this()] {
    if (self->busy_) {
      self->closing_ = true;
    } else {
      self->close();
    }
  });
}

void http_session::abandon() {
  boost::asio::post(stream_.get_executor(), [self = shared_from_this()] {
    if (self->abandoned_) self->abandoned_->store(true);
    self->closing_ = true;
    self->close();
  });
}

// While a request computes, a readable socket means the client closed it
// (or sent more, which is not a reason to stop: nothing is pipelined).
void http_session::watch_for_disconnect() {
  stream_.socket().async_wait(
      tcp::socket::wait_read, [self = shared_from_this()](beast::error_code ec) {
        if (ec || !self->abandoned_) return;  // the answer came first
        char byte = 0;
        beast::error_code peek_ec;
        const std::size_t n = self->stream_.socket().receive(boost::asio::buffer(&byte, 1),
                                                             tcp::socket::message_peek, peek_ec);
        if (peek_ec || n == 0) self->abandoned_->store(true);
      });
}

void http_session::read_header() {
  if (state_.stopping || closing_) return close();
  busy_ = false;
  method_.clear();
  target_.clear();
  route_pattern_.clear();
  parser_.emplace();
  // The body's limit is applied once the header has passed the gate (a
  // request without the token is a 401, whatever its length).
  parser_->body_limit(std::numeric_limits<std::uint64_t>::max());
  parser_->header_limit(static_cast<std::uint32_t>(state_.config.max_header_bytes));
  // Waiting for the next request (or the first one) is the idle time.
  stream_.expires_after(state_.config.idle_timeout);
  http::async_read_header(
      stream_, buffer_, *parser_,
      [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_header(ec); });
}

void http_session::on_header(beast::error_code ec) {
  busy_ = true;
  if (ec == http::error::end_of_stream || ec == beast::error::timeout ||
      ec == boost::asio::error::operation_aborted || ec == boost::asio::error::connection_reset) {
    return close();
  }
  if (ec == http::error::body_limit) {  // a Content-Length over the limit, seen in the header
    return reject(
        413, "body-too-large", "Content Too Large",
        "the request body exceeds " + std::to_string(state_.config.max_body_bytes) + " bytes");
  }
  if (ec == http::error::header_limit) {
    return reject(
        431, "header-too-large", "Request Header Fields Too Large",
        "the request header exceeds " + std::to_string(state_.config.max_header_bytes) + " bytes");
  }
  if (ec)
    return reject(400, "malformed-request", "Bad Request",
                  "malformed HTTP request: " + ec.message());
  const auto& header = parser_->get();
  method_ = api::printable_utf8(header.method_string(), 64);
  target_ = api::printable_utf8(redacted(header.target()), 2048);
  started_ = clock::now();
  if (!admit()) return;
  if (carries_body(header.method()) && !header.has_content_length() && !header.chunked()) {
    return reject(411, "length-required", "Length Required",
                  "a " + method_ + " request needs a Content-Length (or chunked) body");
  }
  if (header.has_content_length() && parser_->content_length() &&
      *parser_->content_length() > state_.config.max_body_bytes) {
    return reject(
        413, "body-too-large", "Content Too Large",
        "the request body exceeds " + std::to_string(state_.config.max_body_bytes) + " bytes");
  }
  parser_->body_limit(state_.config.max_body_bytes);
  if (!hold_body()) return;
  if (beast::iequals(header[http::field::expect], "100-continue")) {
    continue_ = std::make_shared<http::response<http::empty_body>>(http::status::continue_,
                                                                   header.version());
    stream_.expires_after(state_.config.read_timeout);
    return http::async_write(stream_, *continue_,
                             [self = shared_from_this()](beast::error_code e, std::size_t) {
                               if (e) return self->close();
                               self->read_body();
                             });
  }
  read_body();
}

// The body about to be read counts against --max-buffered-bytes until its
// response is written: the Content-Length, or the whole --max-body when
// chunked. Over the limit: 503, and the body is not read.
bool http_session::hold_body() {
  const std::size_t bytes = parser_->chunked() ? state_.config.max_body_bytes
                            : parser_->content_length()
                                ? static_cast<std::size_t>(*parser_->content_length())
                                : 0;
  if (bytes == 0) return true;
  body_hold_ = state_.buffered.try_take(bytes);
  if (body_hold_) return true;
  reject(503, "busy", "Service Unavailable", over_buffered(bytes), {{"Retry-After", "1"}});
  return false;
}

std::string http_session::over_buffered(std::size_t bytes) const {
  return "connections hold " + std::to_string(state_.buffered.held()) +
         " bytes of requests and responses; " + std::to_string(bytes) +
         " more would pass the limit of " + std::to_string(state_.buffered.max()) +
         " (--max-buffered-bytes); retry shortly";
}

void http_session::read_body() {
  stream_.expires_after(state_.config.read_timeout);
  http::async_read(
      stream_, buffer_, *parser_,
      [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_body(ec); });
}

void http_session::on_body(beast::error_code ec) {
  if (ec == http::error::body_limit) {
    return reject(
        413, "body-too-large", "Content Too Large",
        "the request body exceeds " + std::to_string(state_.config.max_body_bytes) + " bytes");
  }
  if (ec == beast::error::timeout || ec == boost::asio::error::operation_aborted ||
      ec == http::error::end_of_stream || ec == boost::asio::error::connection_reset) {
    return close();
  }
  if (ec)
    return reject(400, "malformed-request", "Bad Request",
                  "malformed HTTP request: " + ec.message());
  answer();
}

// A WebSocket upgrade of a route the table names as one: the API reads the
// request into what it opens (or refuses it), and the socket goes to that
// protocol. A plain request there is the API's 426.
bool http_session::upgrade_stream(http::request<http::string_body>& request,
                                  const api::request& call, const api::route& route) {
  if (route.protocol.empty() || !websocket::is_upgrade(request)) return false;
  auto opened = state_.service.routes().upgrade(call);
  if (auto* refusal = std::get_if<api::response>(&opened)) {
    respond(std::move(*refusal), route.pattern, request.version(), false, false);
    return true;
  }
  auto& plan = std::get<api::stream::upgrade>(opened);
  if (auto* fox = std::get_if<api::stream::foxglove_upgrade>(&plan)) {
    if (fox->simulation) {
      check_foxglove_start(std::move(request), std::move(*fox));
    } else {
      open_foxglove(request, std::move(*fox));
    }
    return true;
  }
  std::shared_ptr<void> held = hand_over_to_stream();
  if (!held) return true;
  std::shared_ptr<stream_connection> stream;
  if (auto* replay = std::get_if<api::stream::replay_upgrade>(&plan)) {
    stream = std::make_shared<json_stream>(std::move(stream_), state_, std::move(*replay));
  } else {
    stream = std::make_shared<json_stream>(std::move(stream_), state_);
  }
  stream->hold(std::move(held));
  stream->accept(request);
  return true;
}

// A stream slot (503 when --max-streams are open, or
// --max-streams-per-client from this client), the access-log line of the
// upgrade, and the connection's timeouts left to the stream's own. What the
// stream must hold while it lives is returned (null: refused).
std::shared_ptr<void> http_session::hand_over_to_stream() {
  std::shared_ptr<void> client_slot =
      state_.client_streams.try_take(client_, state_.config.max_streams_per_client);
  if (!client_slot) {
    reject(503, "busy", "Service Unavailable",
           "this client has " + std::to_string(state_.config.max_streams_per_client) +
               " streams open; try again later",
           {{"Retry-After", "1"}});
    return nullptr;
  }
  if (!state_.service.admission().try_open_stream(state_.config.max_streams)) {
    reject(503, "busy", "Service Unavailable",
           "the server has " + std::to_string(state_.config.max_streams) +
               " streams open; try again later",
           {{"Retry-After", "1"}});
    return nullptr;
  }
  const double seconds = std::chrono::duration<double>(clock::now() - started_).count();
  state_.service.metrics().observe(route_pattern_, 101, seconds);
  if (state_.access_log) state_.access_log({client_, method_, target_, 101, seconds});
  stream_.expires_never();
  auto held = std::make_shared<std::pair<std::shared_ptr<void>, std::shared_ptr<void>>>(
      std::move(connection_slot_), std::move(client_slot));
  return held;
}

// ?start= is checked as a computation (a compute slot, the worker pool):
// its setup may compute a stabilizer. The answer to a refused one is the
// problem start_live would have thrown, errors[] and all.
void http_session::check_foxglove_start(http::request<http::string_body> request,
                                        api::stream::foxglove_upgrade source) {
  std::shared_ptr<void> compute_slot = state_.computations.try_take("", state_.compute_capacity());
  if (!compute_slot) {
    return reject(503, "busy", "Service Unavailable",
                  "the server is computing or queueing " +
                      std::to_string(state_.compute_capacity()) +
                      " requests already; try again later",
                  {{"Retry-After", "1"}});
  }
  auto guard = boost::asio::make_work_guard(stream_.get_executor());
  boost::asio::post(state_.workers, [self = shared_from_this(), request = std::move(request),
                                     source = std::move(source), guard = std::move(guard),
                                     compute_slot = std::move(compute_slot)]() mutable {
    std::optional<api::api_error> problem;
    try {
      api::stream::check_live(self->state_.service, *source.simulation);
    } catch (const std::exception&) {
      problem = api::current_problem();
    }
    compute_slot.reset();
    boost::asio::post(self->stream_.get_executor(), [self, request = std::move(request),
                                                     source = std::move(source),
                                                     problem = std::move(problem)]() mutable {
      if (self->state_.stopping) {  // the streams have been told already
        return self->reject(503, "busy", "Service Unavailable", "the server is stopping");
      }
      if (!problem) return self->open_foxglove(request, std::move(source));
      if (self->started_ == clock::time_point{}) self->started_ = clock::now();
      self->send(to_beast(api::problem_response(*problem), 11, false), self->route_pattern_);
    });
    guard.reset();
  });
}

void http_session::open_foxglove(const http::request<http::string_body>& request,
                                 api::stream::foxglove_upgrade source) {
  std::shared_ptr<void> held = hand_over_to_stream();
  if (!held) return;
  auto stream = std::make_shared<foxglove_stream>(std::move(stream_), state_, std::move(source));
  stream->hold(std::move(held));
  stream->accept(request, std::string(foxglove_stream::subprotocol));
}

// The header's checks in order (request_gate.hpp); false when refused.
bool http_session::admit() {
  const auto& header = parser_->get();
  client_ = forwarded_client(header, peer_, state_.config.trusted_proxies);
  auto verdict = server::admit(header, state_.policy,
                               [this](std::string_view path) { return is_open_path(path); });
  if (auto* no = std::get_if<refusal>(&verdict)) {
    reject(no->status, no->slug, no->title, no->detail, std::move(no->headers));
    return false;
  }
  route_target_ = std::move(std::get<admitted>(verdict).target);
  return true;
}

// Liveness and the viewer's own files need no token; streams always do.
bool http_session::is_open_path(std::string_view path) const {
  if (path == "/healthz") return true;
  if (path.starts_with("/api/")) return false;
  const api::request probe{"GET", std::string(path), "", ""};
  return state_.service.routes().route_of(probe).pattern == api::router::static_route;
}

// CORS preflight (only when --allow-origin is set): what a cross-origin
// page may send.
void http_session::answer_preflight(const http::request<http::string_body>& request) {
  api::response r;
  r.status = 204;
  r.content_type.clear();
  r.headers = cors_headers(request[http::field::origin], state_.policy);
  if (!r.headers.empty()) {
    std::string methods;
    for (const std::string& m : state_.policy.implemented_methods) {
      methods += (methods.empty() ? "" : ", ") + m;
    }
    r.headers.emplace_back("Access-Control-Allow-Methods", methods);
    r.headers.emplace_back("Access-Control-Allow-Headers", "Authorization, Content-Type");
    r.headers.emplace_back("Access-Control-Max-Age", "600");
  }
  send(to_beast(std::move(r), request.version(), request.keep_alive() && !state_.stopping), "");
}

void http_session::answer() {
  http::request<http::string_body> request = parser_->release();
  if (request.method() == http::verb::options) return answer_preflight(request);
  // HEAD is GET without the body, for every GET route (RFC 9110 §9.3.2).
  const bool head = request.method() == http::verb::head;
  api::request call{head ? "GET" : method_, route_target_,
                    std::string(request[http::field::content_type]), std::move(request.body()),
                    std::string(request[http::field::if_none_match])};
  const api::route route = state_.service.routes().route_of(call);
  route_pattern_ = route.pattern;
  if (upgrade_stream(request, call, route)) return;
  const unsigned version = request.version();
  const bool keep_alive = request.keep_alive();
  auto cors = cors_headers(request[http::field::origin], state_.policy);
  if (route.cost == api::route_cost::instant) {  // health, metrics: answered right here
    api::response r = state_.service.handle(call);
    r.headers.insert(r.headers.end(), cors.begin(), cors.end());
    return respond(std::move(r), route.pattern, version, keep_alive, head);
  }
  std::shared_ptr<void> compute_slot;
  if (route.cost == api::route_cost::compute) {
    compute_slot = state_.computations.try_take("", state_.compute_capacity());
    if (!compute_slot) {
      return reject(503, "busy", "Service Unavailable",
                    "the server is computing or queueing " +
                        std::to_string(state_.compute_capacity()) +
                        " requests already; try again later",
                    {{"Retry-After", "1"}}, keep_alive);
    }
  }
  // Reads and computations run off the socket threads, each on a pool of
  // its own, so that reads never wait behind a long computation. The guard
  // keeps the socket threads running meanwhile.
  abandoned_ = std::make_shared<std::atomic<bool>>(false);
  call.abandoned = abandoned_;
  watch_for_disconnect();
  auto guard = boost::asio::make_work_guard(stream_.get_executor());
  auto work = [self = shared_from_this(), call = std::move(call), version, keep_alive, head,
               pattern = route.pattern, cors, guard = std::move(guard),
               compute_slot = std::move(compute_slot)]() mutable {
    api::response result = self->handle_safely(call);
    compute_slot.reset();
    result.headers.insert(result.headers.end(), cors.begin(), cors.end());
    boost::asio::post(self->stream_.get_executor(), [self, result = std::move(result), pattern,
                                                     version, keep_alive, head]() mutable {
      self->respond(std::move(result), pattern, version, keep_alive, head);
    });
    guard.reset();
  };
  if (route.cost == api::route_cost::compute) {
    boost::asio::post(state_.workers, std::move(work));
  } else {
    boost::asio::post(state_.readers, std::move(work));
  }
}

// The router answers every failure with a problem; what escapes it even so
// (memory exhausted while writing one) is a fixed 500 here, and a log line,
// never an exception on a worker thread (which would end the process).
api::response http_session::handle_safely(const api::request& call) const noexcept {
  try {
    return state_.service.handle(call);
  } catch (const std::exception& e) {
    state_.log_error(std::string("unanswered request: ") + e.what());
  } catch (...) {
    state_.log_error("unanswered request: an exception that is not a std::exception");
  }
  return api::unanswered_response();
}

// `keep_alive` only once the whole request has been read; a refusal of a
// header alone closes the connection (its body, if any, is unread).
void http_session::reject(int status, const std::string& slug, const std::string& title,
                          const std::string& detail,
                          std::vector<std::pair<std::string, std::string>> extra, bool keep_alive) {
  if (started_ == clock::time_point{}) started_ = clock::now();
  api::api_error problem(status, slug, title, detail);
  problem.headers = std::move(extra);
  send(to_beast(api::problem_response(problem), 11, keep_alive && !closing_ && !state_.stopping),
       route_pattern_);
}

void http_session::respond(api::response r, const std::string& route, unsigned version,
                           bool keep_alive, bool head) {
  const bool keep = keep_alive && !closing_ && !state_.stopping;
  if (!r.body_pieces) return send(to_beast(std::move(r), version, keep, head), route);
  body_hold_.reset();
  response_hold_ = state_.buffered.try_take(max_piece_bytes);
  if (!response_hold_) {
    api::api_error busy(503, "busy", "Service Unavailable", over_buffered(max_piece_bytes));
    busy.headers.emplace_back("Retry-After", "1");
    return send(to_beast(api::problem_response(busy), version, keep), route);
  }
  http::response<http::empty_body> header{static_cast<http::status>(r.status), version};
  set_header(header, r);
  header.keep_alive(keep);
  answered(r.status, route);
  const pieces_writer::settings settings{
      state_.readers, state_.config.read_timeout,
      [&state = state_](const std::string& what) { state.log_error(what); }};
  pieces_writer::start(stream_, settings, std::move(header), std::move(r.body_pieces), head,
                       [self = shared_from_this()](beast::error_code ec, bool close_after) {
                         self->on_write(close_after, ec);
                       });
}

// The request is answered: the disconnect watch ends, the metrics and the
// access log see it.
void http_session::answered(int status, const std::string& route) {
  if (abandoned_) {
    abandoned_.reset();
    beast::error_code ignored;
    stream_.socket().cancel(ignored);  // the disconnect watch
  }
  const double seconds = std::chrono::duration<double>(clock::now() - started_).count();
  state_.service.metrics().observe(route, status, seconds);
  if (state_.access_log) state_.access_log({client_, method_, target_, status, seconds});
}

void http_session::send(http::response<http::string_body> response, const std::string& route) {
  body_hold_.reset();  // the request is answered
  // A large response counts against --max-buffered-bytes while it is
  // written; one that would pass it is dropped for a 503.
  if (const std::size_t bytes = response.body().size(); bytes > unbuffered_response_bytes) {
    response_hold_ = state_.buffered.try_take(bytes);
    if (!response_hold_) {
      // What was created stays (its Location is kept): only the answer is lost.
      api::api_error busy(503, "busy", "Service Unavailable", over_buffered(bytes));
      busy.headers.emplace_back("Retry-After", "1");
      if (const auto location = response.find(http::field::location); location != response.end()) {
        busy.headers.emplace_back("Location", std::string(location->value()));
      }
      response = to_beast(api::problem_response(busy), response.version(), response.keep_alive());
    }
  }
  answered(static_cast<int>(response.result_int()), route);
  response_ = std::make_shared<http::response<http::string_body>>(std::move(response));
  const bool close_after = response_->need_eof();
  stream_.expires_after(state_.config.read_timeout);
  http::async_write(stream_, *response_,
                    [self = shared_from_this(), close_after](beast::error_code ec, std::size_t) {
                      self->on_write(close_after, ec);
                    });
}

void http_session::on_write(bool close_after, beast::error_code ec) {
  response_.reset();
  response_hold_.reset();
  body_hold_.reset();
  started_ = {};
  if (ec || close_after || closing_ || state_.stopping) return close();
  read_header();
}

void http_session::close() {
  busy_ = false;
  beast::error_code ignored;
  stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
  stream_.socket().close(ignored);
}

}  // namespace formation::server
