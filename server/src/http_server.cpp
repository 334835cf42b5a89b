#include "http_server.hpp"

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/strand.hpp>
#include <optional>
#include <stdexcept>
#include <thread>
#include <vector>

#include "http_session.hpp"

namespace formation::server {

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
// robin), with a strand of its own: the threads do not contend for one
// scheduler. The guards keep idle contexts running until stop().
struct http_server::impl {
  using guard = boost::asio::executor_work_guard<boost::asio::io_context::executor_type>;

  impl(api::service& service, server_config config, std::function<void(const request_record&)> log)
      : state(service, config, std::move(log)) {
    const int n = std::max(1, config.io_threads);
    for (int i = 0; i < n; ++i) {
      contexts.push_back(std::make_unique<boost::asio::io_context>(1));
      guards.emplace_back(contexts.back()->get_executor());
    }
    acceptor.emplace(boost::asio::make_strand(*contexts.front()));
  }

  void accept() {
    boost::asio::io_context& next = *contexts[next_context++ % contexts.size()];
    acceptor->async_accept(
        boost::asio::make_strand(next), [this](beast::error_code ec, tcp::socket socket) {
          if (ec || state.stopping) return;  // closed by stop(), or failed
          auto session = std::make_shared<http_session>(std::move(socket), state);
          state.add_session(session);
          session->start();
          accept();
        });
  }

  std::vector<std::unique_ptr<boost::asio::io_context>> contexts;
  std::vector<guard> guards;
  std::size_t next_context = 0;
  server_state state;
  std::optional<tcp::acceptor> acceptor;
};

http_server::http_server(api::service& service, server_config config,
                         std::function<void(const request_record&)> access_log)
    : impl_(std::make_unique<impl>(service, config, std::move(access_log))) {}

http_server::~http_server() { impl_->state.workers.join(); }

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

void http_server::stop() {
  boost::asio::post(impl_->acceptor->get_executor(), [this] {
    impl_->state.stopping = true;
    beast::error_code ignored;
    impl_->acceptor->close(ignored);
    for (const auto& session : impl_->state.live_sessions()) session->stop();
    // Each context now runs until its last connection has closed.
    for (auto& g : impl_->guards) g.reset();
  });
}

}  // namespace formation::server
