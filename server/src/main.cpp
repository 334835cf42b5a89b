// formation-server: the formation control API over HTTP on 127.0.0.1.
// Prints "listening on http://HOST:PORT" once ready; SIGTERM/SIGINT stop it
// gracefully (exit 0).
#include <spdlog/async.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/address.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <cctype>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <stdexcept>
#include <thread>

#include "access_log_sink.hpp"
#include "formation/api/service.hpp"
#include "formation/api/store.hpp"
#include "http_server.hpp"

namespace {

namespace fs = formation::server;
namespace fa = formation::api;

struct options {
  fs::server_config server;
  fa::limits limits;
  std::string data_dir = "./data";
  std::string database;  // a PostgreSQL URL; empty: the SQLite file under data_dir
  std::string replica_name;
  double lease_seconds = 10.0;
  std::string web_root = FORMATION_DEFAULT_WEB_ROOT;  // the source tree's clients/web
  long read_timeout = 30;
  long idle_timeout = 60;
  long stream_idle_timeout = 30;
  std::string auth_token_file;
  bool insecure = false;
  long shutdown_grace = 10;
  double stream_start_timeout = 10.0;
  std::int64_t max_stored_bytes = std::int64_t{8} << 30;
};

// Access control and connection limits (docs/security.md).
void define_access(CLI::App& app, options& o) {
  app.add_option("--auth-token-file", o.auth_token_file,
                 "file holding the bearer token every request but /healthz and the viewer's "
                 "files must carry (else $FORMATION_AUTH_TOKEN; neither: no authentication)");
  app.add_option("--allow-host", o.server.allow_hosts,
                 "host names requests may name besides the loopback names and the bound "
                 "address (\"*\": any; repeatable)");
  app.add_option("--allow-origin", o.server.allow_origins,
                 "origins (scheme://host:port) other than the server's own that may open "
                 "WebSockets and get CORS headers (\"*\": any; repeatable)");
  app.add_option("--trusted-proxy", o.server.trusted_proxies,
                 "addresses of reverse proxies whose X-Forwarded-For is believed (repeatable)");
  app.add_option("--shutdown-grace", o.shutdown_grace,
                 "seconds in-flight work may go on after SIGTERM/SIGINT before it is cancelled")
      ->check(CLI::Range(0L, 3600L))
      ->capture_default_str();
  app.add_flag("--insecure", o.insecure,
               "allow listening on a non-loopback address without a token");
  app.add_option("--max-connections", o.server.max_connections,
                 "connections open at once, HTTP and streams (more: 503 and closed)")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  app.add_option("--max-buffered-bytes", o.server.max_buffered_bytes,
                 "bytes of request bodies and responses all HTTP connections hold at once "
                 "(more: 503)")
      ->check(CLI::Range(std::size_t{1} << 20, std::size_t{1} << 40))
      ->capture_default_str();
  app.add_option("--max-stream-replies", o.server.max_stream_reply_bytes,
                 "bytes of replies waiting for a stream client that does not read them "
                 "(more: closed with 1008)")
      ->check(CLI::Range(std::size_t{4096}, std::size_t{1} << 30))
      ->capture_default_str();
  app.add_option("--reader-threads", o.server.reader_threads,
                 "threads answering reads (stored documents, files), apart from computations")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  app.add_option("--compute-queue", o.server.compute_queue,
                 "computations that may wait for a --threads worker (more: 503 with Retry-After)")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  app.add_option("--max-streams-per-client", o.server.max_streams_per_client,
                 "streams open at once from one client address (more: 503)")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--stream-start-timeout", o.stream_start_timeout,
                 "seconds a stream may stay open without starting a run (a start message, "
                 "a Foxglove subscribe) before it is closed with 1008")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  app.add_option("--max-stream-frame-bytes", o.server.max_stream_frame_bytes,
                 "bytes of frames one stream may have outstanding (made, not yet written) at a "
                 "finite speed (a quarter at speed max; one frame always passes)")
      ->check(CLI::Range(std::size_t{4096}, std::size_t{1} << 30))
      ->capture_default_str();
}

// The token from --auth-token-file or $FORMATION_AUTH_TOKEN, white space at
// its ends removed; at least 16 printable characters.
std::string read_token(const std::string& file) {
  std::string token;
  if (!file.empty()) {
    std::ifstream in(file);
    if (!in) throw std::runtime_error("cannot read the token file " + file);
    token.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  } else if (const char* env = std::getenv("FORMATION_AUTH_TOKEN")) {
    token = env;
  } else {
    return "";
  }
  const auto blank = [](char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; };
  while (!token.empty() && blank(token.back())) token.pop_back();
  while (!token.empty() && blank(token.front())) token.erase(token.begin());
  if (token.size() < 16 || !std::all_of(token.begin(), token.end(),
                                        [](unsigned char c) { return c > 0x20 && c < 0x7F; })) {
    throw std::runtime_error("the token must be at least 16 printable characters without spaces");
  }
  return token;
}

// Listening beyond loopback with no token lets anyone reach every route.
void check_exposure(const options& o) {
  boost::system::error_code ec;
  const auto address = boost::asio::ip::make_address(o.server.host, ec);
  const bool loopback = o.server.host == "localhost" || (!ec && address.is_loopback());
  if (!loopback && o.server.auth_token.empty() && !o.insecure) {
    throw std::runtime_error("listening on " + o.server.host +
                             " needs a token (--auth-token-file or FORMATION_AUTH_TOKEN), or "
                             "--insecure to accept any client");
  }
}

void define(CLI::App& app, options& o) {
  app.add_option("--host", o.server.host, "address to listen on")->capture_default_str();
  app.add_option("--port", o.server.port, "port (0: any free port)")->capture_default_str();
  app.add_option("--data-dir", o.data_dir, "directory of the SQLite database")
      ->capture_default_str();
  app.add_option("--database", o.database,
                 "a PostgreSQL database (postgresql://user@host:port/name; a password is "
                 "better in ~/.pgpass or $PGPASSWORD than here) instead of the SQLite file "
                 "under --data-dir")
      ->check([](const std::string& url) {
        return url.starts_with("postgresql://") || url.starts_with("postgres://")
                   ? std::string()
                   : std::string("--database takes a postgresql:// URL");
      });
  app.add_option("--replica-name", o.replica_name,
                 "this server's name among those sharing a database: the label replica= of "
                 "every /metrics series (letters, digits, '.', '_', '-'; at most 64)")
      ->check([](const std::string& name) {
        const bool valid =
            !name.empty() && name.size() <= 64 && std::all_of(name.begin(), name.end(), [](char c) {
              return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' ||
                     c == '-';
            });
        return valid ? std::string() : std::string("letters, digits, '.', '_' or '-', 1 to 64");
      });
  app.add_option("--lease-seconds", o.lease_seconds,
                 "how long a run stays this server's without its renewal: a server that "
                 "stops for longer loses its runs to the others sharing the database, "
                 "which store them interrupted (the same on every server)")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  app.add_option("--max-stored-bytes", o.max_stored_bytes,
                 "bytes the database may hold, documents and trajectories (a write past it: "
                 "507; 0: no limit)")
      ->check(CLI::Range(std::int64_t{0}, std::numeric_limits<std::int64_t>::max()))
      ->capture_default_str();
  app.add_option("--web-root", o.web_root,
                 "directory of the browser viewer served at / (\"\": serve none)")
      ->capture_default_str();
  app.add_option("--threads", o.server.worker_threads,
                 "threads computing requests (simulations, stabilizers)")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  app.add_option("--io-threads", o.server.io_threads, "threads running the sockets")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app.add_option("--max-body", o.server.max_body_bytes, "largest request body, bytes")
      ->capture_default_str();
  app.add_option("--max-header", o.server.max_header_bytes, "largest request header, bytes")
      ->capture_default_str();
  app.add_option("--read-timeout", o.read_timeout, "seconds to receive a body or send a response")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--idle-timeout", o.idle_timeout, "seconds a kept-alive connection may idle")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-streams", o.server.max_streams,
                 "WebSocket streams open at once (more: 503)")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--max-stream-message", o.server.max_stream_message_bytes,
                 "largest message a stream client may send, bytes (more: close 1009)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--stream-send-buffer", o.server.stream_send_buffer_bytes,
                 "kernel send buffer of a stream's socket, bytes")
      ->check(CLI::Range(4096, 64 << 20))
      ->capture_default_str();
  app.add_option("--stream-idle-timeout", o.stream_idle_timeout,
                 "seconds a stream may go without hearing from its client (pinged at half)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-agents", o.limits.max_agents, "largest n of a transform")
      ->check(CLI::Range(2, 100000))
      ->capture_default_str();
  app.add_option("--max-steps", o.limits.max_steps, "integrator steps per simulation")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-samples", o.limits.max_samples, "samples per simulation")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--sync-budget-ms", o.limits.sync_budget_ms,
                 "a simulation still running after this answers 202 and goes on")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--max-simulations", o.limits.max_concurrent_simulations,
                 "simulations computed at once (more: 503)")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  app.add_option("--sweep-workers", o.limits.sweep_workers,
                 "threads computing sweep runs, one run each, claimed from the queue every "
                 "server sharing the database fills (0: none)")
      ->check(CLI::Range(0, 256))
      ->capture_default_str();
  app.add_option("--max-sweep-runs", o.limits.max_sweep_runs, "runs of one sweep (more: 422)")
      ->check(CLI::Range(1L, 1'000'000L))
      ->capture_default_str();
  app.add_option("--max-json-depth", o.limits.max_json_depth,
                 "arrays and objects nested in one request body or stream message (deeper: 400)")
      ->check(CLI::Range(2, fa::limits::max_json_depth_ceiling))
      ->capture_default_str();
  app.add_option("--max-live-runs", o.limits.max_live_runs,
                 "simulations run live by streams at once (more: 503)")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--max-compute-seconds", o.limits.max_compute_seconds,
                 "computing time of one request, run or live stream (then: interrupted)")
      ->check(CLI::Range(0.001, 86400.0))
      ->capture_default_str();
  app.add_option("--compute-speed", o.limits.compute_speed,
                 "this machine's speed relative to the cost model's reference machine")
      ->check(CLI::Range(0.001, 1000.0))
      ->capture_default_str();
  app.add_option("--max-agent-steps", o.limits.max_agent_steps,
                 "agents x integrator steps of one simulation (then: stopped, partial)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-sample-agents", o.limits.max_sample_agents,
                 "samples x agents of one simulation (more: 422)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-held-sample-agents", o.limits.max_held_sample_agents,
                 "samples x agents all running simulations may hold at once (a run that "
                 "would pass it: 503)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
}

// SIGTERM/SIGINT: the server stops taking connections and lets what is in
// flight finish for --shutdown-grace; then whatever still runs is cancelled
// (a simulation is stored "interrupted"), and 4 s later a process still not
// done exits anyway (docs/security.md). Watched on a small io_context and
// thread of its own, alive until the server and its work have been joined.
class shutdown_watch {
 public:
  shutdown_watch(fs::http_server& server, fa::service& service, std::chrono::seconds grace,
                 std::shared_ptr<spdlog::logger> log)
      : server_(server), service_(service), grace_(grace), log_(std::move(log)) {
    signals_.async_wait([this](const boost::system::error_code& ec, int signal) {
      if (!ec) on_signal(signal);
    });
    thread_ = std::thread([this] { context_.run(); });
  }
  ~shutdown_watch() {
    context_.stop();
    thread_.join();
  }
  shutdown_watch(const shutdown_watch&) = delete;
  shutdown_watch& operator=(const shutdown_watch&) = delete;

 private:
  void on_signal(int signal) {
    log_->info("signal {}: stopping ({} s of grace)", signal, grace_.count());
    service_.jobs().begin_shutdown();  // the live streams the stop ends are "interrupted"
    server_.stop();
    grace_timer_.expires_after(grace_);
    grace_timer_.async_wait([this](const boost::system::error_code& ec) {
      if (ec) return;
      log_->warn("the grace period is over: cancelling what still runs");
      // The runs first: a synchronous request's run, cancelled again as its
      // connection is abandoned, is then stored "interrupted" too.
      service_.jobs().cancel_all(fa::simulation_jobs::stop_cause::shutdown);
      server_.cancel_in_flight();
      force_timer_.expires_after(std::chrono::seconds(4));
      force_timer_.async_wait([this](const boost::system::error_code& e) {
        if (e) return;
        log_->error("still running 4 s after the grace period: exiting now");
        spdlog::shutdown();
        std::_Exit(0);
      });
    });
  }

  fs::http_server& server_;
  fa::service& service_;
  std::chrono::seconds grace_;
  std::shared_ptr<spdlog::logger> log_;
  boost::asio::io_context context_;
  boost::asio::signal_set signals_{context_, SIGINT, SIGTERM};
  boost::asio::steady_timer grace_timer_{context_};
  boost::asio::steady_timer force_timer_{context_};
  std::thread thread_;
};

std::shared_ptr<spdlog::logger> make_log() {
  // stderr is unbuffered by default: a write(2) per access-log line. It is
  // given a buffer, flushed every second, at warnings and at exit.
  static char stderr_buffer[1 << 16];
  std::setvbuf(stderr, stderr_buffer, _IOFBF, sizeof stderr_buffer);
  // The lines are written where they are logged, into that buffer (a copy
  // under the sink's mutex): a logging thread would cost a wake-up and a
  // context switch per request, more than the line itself.
  auto log =
      std::make_shared<spdlog::logger>("formation", std::make_shared<fs::buffered_stderr_sink>());
  spdlog::register_logger(log);
  log->flush_on(spdlog::level::warn);
  spdlog::flush_every(std::chrono::seconds(1));
  log->set_pattern("%Y-%m-%dT%H:%M:%S.%e %l %v");
  return log;
}

void configure(fa::service& service, const options& o, const std::shared_ptr<spdlog::logger>& log) {
  for (const std::string& w : service.startup_warnings()) log->warn("{}", w);
  if (!o.web_root.empty()) {
    try {
      service.serve_files(o.web_root);
    } catch (const std::invalid_argument& e) {  // not a directory
      log->warn("{}: the viewer is not served", e.what());
    }
  }
  service.routes().on_internal_error = [log](const std::string& what) {
    log->error("internal error: {}", what);
  };
}

// The name under which this server computes runs (store::lease): its
// --replica-name, else its host's name.
std::string run_owner(const options& o) {
  if (!o.replica_name.empty()) return o.replica_name;
  std::array<char, 256> host{};
  if (gethostname(host.data(), host.size() - 1) != 0) return "local";
  return host.data();
}

// Serves until a signal has stopped the server and everything it started
// has been joined.
void serve(options& o, const std::shared_ptr<spdlog::logger>& log) {
  o.server.auth_token = read_token(o.auth_token_file);
  check_exposure(o);
  std::unique_ptr<fa::store> db;
  if (o.database.empty()) {
    std::filesystem::create_directories(o.data_dir);
    db = fa::open_store((std::filesystem::path(o.data_dir) / "formation.sqlite").string());
  } else {
    db = fa::open_store(o.database);
  }
  db->set_max_bytes(o.max_stored_bytes);
  fa::service service(*db, o.limits, {run_owner(o), o.lease_seconds});
  service.metrics().set_replica(o.replica_name);
  configure(service, o, log);
  fs::http_server server(service, o.server, [log](const fs::request_record& r) {
    log->info("{} {} {} {} {:.3f} ms", r.client, r.method, r.target, r.status, r.seconds * 1e3);
  });
  server.set_error_log([log](const std::string& what) { log->error("{}", what); });
  const unsigned short port = server.start();
  shutdown_watch watch(server, service, std::chrono::seconds(o.shutdown_grace), log);
  std::cout << "listening on http://" << o.server.host << ":" << port << std::endl;
  server.run();
  server.join();              // the requests computing
  service.jobs().join_all();  // the runs in the background (cancelled after the grace)
}

int server_main(int argc, char** argv) {
  CLI::App app{"formation-server: multi-agent formation control over HTTP", "formation-server"};
  options o;
  define(app, o);
  define_access(app, o);
  CLI11_PARSE(app, argc, argv);
  o.server.read_timeout = std::chrono::seconds(o.read_timeout);
  o.server.idle_timeout = std::chrono::seconds(o.idle_timeout);
  o.server.stream_idle_timeout = std::chrono::seconds(o.stream_idle_timeout);
  o.server.stream_start_timeout =
      std::chrono::milliseconds(std::lround(o.stream_start_timeout * 1e3));
  o.limits.max_body_bytes = o.server.max_body_bytes;
  const auto log = make_log();
  try {
    serve(o, log);
    log->info("stopped");
    spdlog::shutdown();  // flushes the queue
    return 0;
  } catch (const std::exception& e) {
    log->critical("{}", e.what());
    spdlog::shutdown();
    return 1;
  }
}

}  // namespace

// What escapes server_main (an allocation failing while the options are
// defined, the log failing to open) ends the program with status 1 instead of
// std::terminate.
int main(int argc, char** argv) {
  try {
    return server_main(argc, argv);
  } catch (...) {
    std::fputs("formation-server: failed to start\n", stderr);
    return 1;
  }
}
