#include "http_server.hpp"

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/strand.hpp>
#include <stdexcept>
#include <thread>
#include <vector>

#include "http_session.hpp"

namespace formation::server {

void server_state::add_session(const std::shared_ptr<http_session>& s) {
  const std::lock_guard lock(sessions_mutex);
  std::erase_if(sessions, [](const std::weak_ptr<http_session>& w) { return w.expired(); });
  sessions.push_back(s);
}

std::vector<std::shared_ptr<http_session>> server_state::live_sessions() {
  const std::lock_guard lock(sessions_mutex);
  std::vector<std::shared_ptr<http_session>> out;
  for (const auto& w : sessions) {
    if (auto s = w.lock()) out.push_back(std::move(s));
  }
  return out;
}

struct http_server::impl {
  impl(api::service& service, server_config config, std::function<void(const request_record&)> log)
      : state(service, config, std::move(log)), acceptor(boost::asio::make_strand(context)) {}

  void accept() {
    acceptor.async_accept(boost::asio::make_strand(context),
                          [this](beast::error_code ec, tcp::socket socket) {
                            if (ec || state.stopping) return;  // closed by stop(), or failed
                            auto session = std::make_shared<http_session>(std::move(socket), state);
                            state.add_session(session);
                            session->start();
                            accept();
                          });
  }

  boost::asio::io_context context;
  server_state state;
  tcp::acceptor acceptor;
};

http_server::http_server(api::service& service, server_config config,
                         std::function<void(const request_record&)> access_log)
    : impl_(std::make_unique<impl>(service, config, std::move(access_log))) {}

http_server::~http_server() { impl_->state.workers.join(); }

unsigned short http_server::start() {
  const server_config& c = impl_->state.config;
  tcp::resolver resolver(impl_->context);
  const auto endpoints = resolver.resolve(c.host, std::to_string(c.port));
  if (endpoints.empty()) throw std::runtime_error("cannot resolve " + c.host);
  const tcp::endpoint endpoint = endpoints.begin()->endpoint();
  tcp::acceptor& a = impl_->acceptor;
  a.open(endpoint.protocol());
  a.set_option(boost::asio::socket_base::reuse_address(true));
  a.bind(endpoint);
  a.listen(boost::asio::socket_base::max_listen_connections);
  impl_->accept();
  return a.local_endpoint().port();
}

void http_server::run() {
  const int extra = std::max(0, impl_->state.config.io_threads - 1);
  std::vector<std::thread> threads;
  threads.reserve(static_cast<std::size_t>(extra));
  for (int i = 0; i < extra; ++i) threads.emplace_back([this] { impl_->context.run(); });
  impl_->context.run();
  for (std::thread& t : threads) t.join();
}

void http_server::stop() {
  boost::asio::post(impl_->acceptor.get_executor(), [this] {
    impl_->state.stopping = true;
    beast::error_code ignored;
    impl_->acceptor.close(ignored);
    for (const auto& session : impl_->state.live_sessions()) session->stop();
  });
}

}  // namespace formation::server
