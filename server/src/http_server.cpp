#include "http_server.hpp"

#include <algorithm>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>
#include <cctype>
#include <optional>
#include <stdexcept>
#include <thread>
#include <vector>

#include "formation/api/problem.hpp"
#include "http_session.hpp"

namespace formation::server {
namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The loopback names, the bound address and --allow-host; any host when
// bound to every address with no --allow-host (remote clients then name the
// machine as they know it, and a token is required: main.cpp).
std::vector<std::string> allowed_hosts(const server_config& c) {
  const std::string bound = lower(c.host);
  if (c.allow_hosts.empty() && (bound == "0.0.0.0" || bound == "::")) return {};
  std::vector<std::string> out = {"localhost", "127.0.0.1", "::1", bound};
  for (const std::string& h : c.allow_hosts) out.push_back(lower(h));
  return out;
}

access_policy policy_of(const api::service& service, const server_config& c) {
  access_policy p;
  p.token = c.auth_token;
  p.allowed_hosts = allowed_hosts(c);
  for (const std::string& o : c.allow_origins) p.allowed_origins.push_back(lower(o));
  for (const api::route& r : service.routes().routes()) p.implemented_methods.insert(r.method);
  p.implemented_methods.insert("HEAD");                                     // wherever GET is
  if (!p.allowed_origins.empty()) p.implemented_methods.insert("OPTIONS");  // CORS preflight
  return p;
}

}  // namespace

server_state::server_state(api::service& s, server_config c,
                           std::function<void(const request_record&)> log)
    : service(s),
      config(std::move(c)),
      policy(policy_of(s, config)),
      buffered(config.max_buffered_bytes),
      access_log(std::move(log)),
      workers(static_cast<std::size_t>(config.worker_threads)),
      readers(static_cast<std::size_t>(config.reader_threads)) {}

int server_state::compute_capacity() const noexcept {
  return config.worker_threads + config.compute_queue;
}

std::shared_ptr<void> byte_budget::try_take(std::size_t bytes) {
  std::size_t held = held_.load();
  do {
    if (bytes > max_ || held > max_ - bytes) return nullptr;
  } while (!held_.compare_exchange_weak(held, held + bytes));
  // points to the budget, not owned: the deleter only gives the bytes back
  return std::shared_ptr<void>(static_cast<void*>(this), [this, bytes](void*) { held_ -= bytes; });
}

// What a handle points to: giving it back when the last copy goes.
struct slot_counter::slot {
  slot_counter& owner;
  std::string key;
  ~slot() { owner.give_back(key); }
};

std::shared_ptr<void> slot_counter::try_take(const std::string& key, int max) {
  {
    const std::lock_guard lock(mutex_);
    const auto found = held_.find(key);
    if (found != held_.end() && found->second >= max) return nullptr;
    if (max <= 0) return nullptr;
    ++held_[key];
    ++total_;
  }
  return std::shared_ptr<slot>(new slot{*this, key});
}

void slot_counter::give_back(const std::string& key) {
  const std::lock_guard lock(mutex_);
  --total_;
  if (--held_[key] == 0) held_.erase(key);
}

int slot_counter::held(const std::string& key) const {
  const std::lock_guard lock(mutex_);
  const auto found = held_.find(key);
  return found == held_.end() ? 0 : found->second;
}

int slot_counter::total() const {
  const std::lock_guard lock(mutex_);
  return total_;
}

void server_state::add_session(const std::shared_ptr<stoppable>& s) {
  const std::lock_guard lock(sessions_mutex);
  std::erase_if(sessions, [](const std::weak_ptr<stoppable>& w) { return w.expired(); });
  sessions.push_back(s);
}

std::vector<std::shared_ptr<stoppable>> server_state::live_sessions() {
  const std::lock_guard lock(sessions_mutex);
  std::vector<std::shared_ptr<stoppable>> out;
  for (const auto& w : sessions) {
    if (auto s = w.lock()) out.push_back(std::move(s));
  }
  return out;
}

// One io_context per socket thread, each connection on one of them (round
// robin): the threads do not contend for one scheduler, and each thread is
// the strand of its connections (connection_stream.hpp). The acceptor and
// its timer are on the first. The guards keep idle contexts running until
// stop().
struct http_server::impl {
  using guard = boost::asio::executor_work_guard<boost::asio::io_context::executor_type>;

  impl(api::service& service, const server_config& config,
       std::function<void(const request_record&)> log)
      : state(service, config, std::move(log)) {
    const int n = std::max(1, config.io_threads);
    for (int i = 0; i < n; ++i) {
      contexts.push_back(std::make_unique<boost::asio::io_context>(1));
      guards.emplace_back(contexts.back()->get_executor());
    }
    acceptor.emplace(contexts.front()->get_executor());
    accept_timer.emplace(acceptor->get_executor());
  }

  void accept() {
    boost::asio::io_context& next = *contexts[next_context++ % contexts.size()];
    acceptor->async_accept(next.get_executor(), [this](beast::error_code ec,
                                                       connection_socket socket) {
      if (state.stopping) return;  // closed by stop()
      if (ec) return accept_later(ec);
      accept_backoff = std::chrono::milliseconds(0);
      std::shared_ptr<void> slot = state.connections.try_take("", state.config.max_connections);
      if (!slot) {
        refuse(std::move(socket));
      } else {
        auto session = std::make_shared<http_session>(std::move(socket), state, std::move(slot));
        state.add_session(session);
        session->start();
      }
      accept();
    });
  }

  // An accept that failed (out of file descriptors, say) is tried again
  // after a pause that doubles up to a second, so that the listener neither
  // spins nor stops for good.
  void accept_later(const beast::error_code& ec) {
    accept_backoff = std::clamp(accept_backoff * 2, std::chrono::milliseconds(10),
                                std::chrono::milliseconds(1000));
    state.log_error("accept failed (" + ec.message() + "); trying again in " +
                    std::to_string(accept_backoff.count()) + " ms");
    accept_timer->expires_after(accept_backoff);
    accept_timer->async_wait([this](beast::error_code timer_ec) {
      if (timer_ec || state.stopping) return;
      accept();
    });
  }

  // Over --max-connections: a 503 written as the connection is accepted,
  // without reading it, then the close.
  void refuse(connection_socket socket) {
    api::api_error busy(503, "busy", "Service Unavailable",
                        "the server has " + std::to_string(state.config.max_connections) +
                            " connections open; try again later");
    const api::response r = api::problem_response(busy);
    auto out = std::make_shared<std::pair<connection_socket, std::string>>(
        std::move(socket), "HTTP/1.1 503 Service Unavailable\r\nContent-Type: " + r.content_type +
                               "\r\nRetry-After: 1\r\nConnection: close\r\nContent-Length: " +
                               std::to_string(r.body.size()) + "\r\n\r\n" + r.body);
    boost::asio::async_write(out->first, boost::asio::buffer(out->second),
                             [out](beast::error_code, std::size_t) {
                               beast::error_code ignored;
                               out->first.shutdown(tcp::socket::shutdown_both, ignored);
                               out->first.close(ignored);
                             });
  }

  std::vector<std::unique_ptr<boost::asio::io_context>> contexts;
  std::vector<guard> guards;
  std::size_t next_context = 0;
  server_state state;
  std::optional<tcp::acceptor> acceptor;
  std::optional<boost::asio::steady_timer> accept_timer;  // on the acceptor's thread
  std::chrono::milliseconds accept_backoff{0};
};

http_server::http_server(api::service& service, const server_config& config,
                         std::function<void(const request_record&)> access_log)
    : impl_(std::make_unique<impl>(service, config, std::move(access_log))) {
  service.set_readiness_probe([&state = impl_->state] {
    std::vector<std::string> reasons;
    if (state.stopping) reasons.emplace_back("the server is stopping");
    if (state.computations.total() >= state.compute_capacity()) {
      reasons.push_back("the compute queue is full (" + std::to_string(state.compute_capacity()) +
                        " running or waiting)");
    }
    return reasons;
  });
}

http_server::~http_server() { join(); }

void http_server::join() {
  impl_->state.workers.join();
  impl_->state.readers.join();
}

void http_server::cancel_in_flight() {
  for (const auto& session : impl_->state.live_sessions()) session->abandon();
}

unsigned short http_server::start() {
  const server_config& c = impl_->state.config;
  tcp::resolver resolver(*impl_->contexts.front());
  const auto endpoints = resolver.resolve(c.host, std::to_string(c.port));
  if (endpoints.empty()) throw std::runtime_error("cannot resolve " + c.host);
  const tcp::endpoint endpoint = endpoints.begin()->endpoint();
  tcp::acceptor& a = *impl_->acceptor;
  a.open(endpoint.protocol());
  a.set_option(boost::asio::socket_base::reuse_address(true));
  a.bind(endpoint);
  a.listen(boost::asio::socket_base::max_listen_connections);
  impl_->accept();
  return a.local_endpoint().port();
}

void http_server::run() {
  std::vector<std::thread> threads;
  for (std::size_t i = 1; i < impl_->contexts.size(); ++i) {
    threads.emplace_back([this, i] { impl_->contexts[i]->run(); });
  }
  impl_->contexts.front()->run();
  for (std::thread& t : threads) t.join();
}

void http_server::set_error_log(std::function<void(const std::string&)> log) {
  impl_->state.error_log = std::move(log);
}

void server_state::log_error(const std::string& what) const {
  if (error_log) error_log(what);
}

void http_server::stop() {
  boost::asio::post(impl_->acceptor->get_executor(), [this] {
    impl_->state.stopping = true;
    beast::error_code ignored;
    impl_->acceptor->close(ignored);
    impl_->accept_timer->cancel();
    for (const auto& session : impl_->state.live_sessions()) session->stop();
    // Each context now runs until its last connection has closed.
    for (auto& g : impl_->guards) g.reset();
  });
}

}  // namespace formation::server
