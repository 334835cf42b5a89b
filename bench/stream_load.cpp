// stream_load: load generator for formation-server's WebSocket stream
// (GET /api/v1/stream). Every client runs on ONE io_context thread,
// so the figures are what one modest client process can see.
//   throughput: one client, n = 100, fps and speed "max": frames/s, bytes per
//               frame, MB/s (bar: >= 2000 frames/s);
//   fanout:     C clients at once, n = 6, fps 30, speed 1: the lateness of each
//               frame on its client's own clock (bar: >= 99 % on time).
// --server-pid adds the server's CPU (utime + stime of /proc/PID/stat) over
// the streaming window and its peak RSS (VmHWM). Output: a readable block,
// then one line "RESULT {json}". Exit code 1 when a stream failed.
#include <sys/resource.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <charconv>
#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using clock_type = std::chrono::steady_clock;
using json = nlohmann::json;

double seconds_between(clock_type::time_point a, clock_type::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// ---- process figures -------------------------------------------------------

struct process_sample {
  bool ok = false;
  double cpu_seconds = 0.0;  // utime + stime
  double max_rss_mb = -1.0;  // VmHWM; < 0: none (a zombie has none)
};

process_sample sample_server(int pid) {
  process_sample s;
  if (pid <= 0) return s;
  const std::string dir = "/proc/" + std::to_string(pid);
  std::ifstream stat_file(dir + "/stat");
  std::string line;
  if (!std::getline(stat_file, line)) return s;
  // The command name (field 2) may hold spaces: count fields after its ')'.
  std::istringstream rest(line.substr(line.rfind(')') + 2));
  std::string field;
  double utime = 0.0, stime = 0.0;
  for (int k = 3; k <= 15 && rest >> field; ++k) {
    if (k == 14) utime = std::stod(field);
    if (k == 15) stime = std::stod(field);
  }
  s.cpu_seconds = (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
  std::ifstream status_file(dir + "/status");
  while (std::getline(status_file, line)) {
    if (line.rfind("VmHWM:", 0) == 0) s.max_rss_mb = std::stod(line.substr(6)) / 1024.0;
  }
  s.ok = true;
  return s;
}

double own_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  const auto tv = [](const timeval& t) {
    return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_usec) * 1e-6;
  };
  return tv(u.ru_utime) + tv(u.ru_stime);
}

// From the first frame of any client to the end of the last stream (not the
// wait for the server's close): the window CPU is measured over.
class window {
 public:
  window(int server_pid, int streams) : server_pid_(server_pid), open_(streams) {}

  void first_frame(clock_type::time_point at) {
    if (begun_) return;
    begun_ = true;
    begin_ = at;
    server_begin_ = sample_server(server_pid_);
    client_begin_ = own_cpu_seconds();
  }
  void stream_ended(clock_type::time_point at) {
    if (--open_ > 0) return;  // RSS is still worth knowing when no frame came
    end_ = at;
    server_end_ = sample_server(server_pid_);
    client_end_ = own_cpu_seconds();
  }
  [[nodiscard]] double seconds() const { return begun_ ? seconds_between(begin_, end_) : 0.0; }
  // in % of one core; nullopt: not measured
  [[nodiscard]] std::optional<double> server_cpu() const {
    if (!server_begin_.ok || !server_end_.ok || seconds() <= 0.0) return std::nullopt;
    return 100.0 * (server_end_.cpu_seconds - server_begin_.cpu_seconds) / seconds();
  }
  [[nodiscard]] std::optional<double> client_cpu() const {
    if (seconds() <= 0.0) return std::nullopt;
    return 100.0 * (client_end_ - client_begin_) / seconds();
  }
  [[nodiscard]] std::optional<double> server_max_rss_mb() const {
    if (!server_end_.ok || server_end_.max_rss_mb < 0.0) return std::nullopt;
    return server_end_.max_rss_mb;
  }

 private:
  int server_pid_;
  int open_;
  bool begun_ = false;
  clock_type::time_point begin_, end_;
  process_sample server_begin_, server_end_;
  double client_begin_ = 0.0, client_end_ = 0.0;
};

// ---- frames ----------------------------------------------------------------

struct frame_fields {
  double t = 0.0;
  long dropped = 0;
};

template <class T>
std::optional<T> number_after(std::string_view text, std::string_view key) {
  const auto at = text.find(key);
  if (at == std::string_view::npos) return std::nullopt;
  T value{};
  const char* first = text.data() + at + key.size();
  if (std::from_chars(first, text.data() + text.size(), value).ec != std::errc{}) {
    return std::nullopt;
  }
  return value;
}

// A frame holds no strings but its keys and "frame", so substring searches
// cannot be fooled by its arrays of numbers. Measured against a stand-in
// server, n = 100 (7.5 KB frames), client CPU per frame read: ~105 µs with
// json::parse (5,600 frames/s at 60 % of a busy core), ~12 µs with this scan
// (30,000 frames/s, the stand-in the limit). What it misses is parsed in full.
std::optional<frame_fields> scan_frame(std::string_view text) {
  if (text.find(R"("type":"frame")") == std::string_view::npos) return std::nullopt;
  const auto t = number_after<double>(text, R"("t":)");
  if (!t) return std::nullopt;
  return frame_fields{*t, number_after<long>(text, R"("dropped":)").value_or(0)};
}

// ---- one stream --------------------------------------------------------------

struct client_stats {
  long frames = 0;
  long long bytes = 0;
  long dropped = 0;
  std::vector<double> lateness;  // seconds, paced runs only
  clock_type::time_point first_frame, last_frame;
  bool summary = false;
  std::string summary_text;     // what the server summed up, shortened
  int server_close_code = -1;   // -1: the server did not close
  std::string transport_error;  // connect, handshake, read or write failed
  std::string problem;          // the server's error message, or a missing summary
};

struct client_config {
  tcp::endpoint endpoint;
  std::string host;             // Host header
  std::string start;            // the start message
  std::optional<double> speed;  // none: "max", no lateness
  double seconds = 0.0;         // > 0: send stop this long after the first frame
  bool full_parse = false;
};

class stream_client : public std::enable_shared_from_this<stream_client> {
 public:
  stream_client(asio::io_context& io, client_config config, window& w)
      : ws_(io), timer_(io), config_(std::move(config)), window_(w) {}

  void start() {
    beast::get_lowest_layer(ws_).expires_after(std::chrono::seconds(10));
    beast::get_lowest_layer(ws_).async_connect(config_.endpoint,
                                               [self = shared_from_this()](beast::error_code ec) {
                                                 if (ec) return self->fail("connect", ec);
                                                 self->handshake();
                                               });
  }
  [[nodiscard]] const client_stats& stats() const { return stats_; }

 private:
  void handshake() {
    beast::get_lowest_layer(ws_).expires_never();  // the websocket's own timeouts from here
    ws_.set_option(timeouts(std::chrono::seconds(30)));
    ws_.read_message_max(16 << 20);
    ws_.async_handshake(response_, config_.host, "/api/v1/stream",
                        [self = shared_from_this()](beast::error_code ec) {
                          if (ec == websocket::error::upgrade_declined) return self->declined();
                          if (ec) return self->fail("handshake", ec);
                          self->send(self->config_.start);
                          self->read();
                        });
  }

  static websocket::stream_base::timeout timeouts(std::chrono::seconds handshake_or_close) {
    auto t = websocket::stream_base::timeout::suggested(beast::role_type::client);
    t.handshake_timeout = handshake_or_close;
    t.idle_timeout = std::chrono::seconds(60);  // a silent server fails, not hangs, the run
    return t;
  }

  void arm_stop() {
    timer_.expires_after(std::chrono::duration_cast<clock_type::duration>(
        std::chrono::duration<double>(config_.seconds)));
    timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec || self->ended_) return;
      self->send(R"({"type":"stop"})");
      // the frames still queued, then the summary, are due at once
      self->timer_.expires_after(std::chrono::seconds(10));
      self->timer_.async_wait([self](beast::error_code wait_ec) {
        if (wait_ec || self->ended_) return;
        self->stats_.problem = "no summary within 10 s of stop";
        self->end(clock_type::now());
      });
    });
  }

  void send(std::string message) {
    if (write_in_flight_) {
      queued_ = std::move(message);  // only the stop can follow the start
      return;
    }
    writing_ = std::move(message);
    write_in_flight_ = true;
    ws_.text(true);
    ws_.async_write(asio::buffer(writing_),
                    [self = shared_from_this()](beast::error_code ec, std::size_t) {
                      self->write_in_flight_ = false;
                      if (ec) return self->fail("write", ec);
                      if (self->queued_) {
                        self->send(*std::exchange(self->queued_, std::nullopt));
                      } else if (self->close_pending_) {
                        self->close();
                      }
                    });
  }

  void read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      const auto arrival = clock_type::now();
      if (ec) return self->on_read_error(ec);
      const std::string_view text(static_cast<const char*>(self->buffer_.data().data()),
                                  self->buffer_.size());
      self->on_message(text, arrival);
      self->buffer_.consume(self->buffer_.size());
      self->read();
    });
  }

  void on_message(std::string_view text, clock_type::time_point arrival) {
    if (ended_) return;
    if (!config_.full_parse) {
      if (const auto frame = scan_frame(text)) return on_frame(*frame, arrival, text.size());
    }
    const json m = json::parse(text, nullptr, false);
    const std::string type = m.is_object() ? m.value("type", "") : "";
    if (type == "frame" && m.contains("t") && m["t"].is_number()) {
      return on_frame({m["t"].get<double>(), m.value("dropped", 0L)}, arrival, text.size());
    }
    if (type == "summary") {
      stats_.summary = true;
      stats_.summary_text = m.value("summary", json::object()).dump().substr(0, 200);
    } else if (type == "error") {
      stats_.problem = m.contains("problem") ? m["problem"].dump() : std::string(text);
    } else {
      stats_.problem = "unexpected message: " + std::string(text.substr(0, 200));
    }
    end(arrival);
  }

  void on_frame(const frame_fields& f, clock_type::time_point arrival, std::size_t bytes) {
    if (stats_.frames == 0) {
      stats_.first_frame = arrival;
      t_first_ = f.t;
      window_.first_frame(arrival);
      // counted from here: the setup (a stabilizer for n = 100) takes seconds
      if (config_.seconds > 0.0) arm_stop();
    }
    stats_.last_frame = arrival;
    ++stats_.frames;
    stats_.bytes += static_cast<long long>(bytes);
    stats_.dropped += f.dropped;
    if (config_.speed) {
      stats_.lateness.push_back(seconds_between(stats_.first_frame, arrival) -
                                (f.t - t_first_) / *config_.speed);
    }
  }

  // The stream is over (summary, error, failure): the server is given 2 s to
  // close it, as the protocol says it does, before the client closes it.
  void end(clock_type::time_point at) {
    if (ended_) return;
    ended_ = true;
    window_.stream_ended(at);
    if (closed_) return;
    timer_.expires_after(std::chrono::seconds(2));
    timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (!ec && !self->closed_) self->close();
    });
  }

  void close() {
    if (write_in_flight_) {
      close_pending_ = true;  // one write at a time: the close follows it
      return;
    }
    close_pending_ = false;
    closing_ = true;
    // A server that does not answer the close is not waited for long: the
    // handshake timeout is also the close's (Beast's own timer, which an
    // early socket close would not cancel, keeping io_context::run going).
    ws_.set_option(timeouts(std::chrono::seconds(2)));
    ws_.async_close(websocket::close_code::normal,
                    [self = shared_from_this()](beast::error_code) { self->finish(); });
  }

  void on_read_error(beast::error_code ec) {
    // set when a close frame came, whatever error the read then ended with
    if (!closing_ && ws_.reason().code != websocket::close_code::none) {
      stats_.server_close_code = ws_.reason().code;
    }
    if (!ended_) {
      stats_.transport_error =
          stats_.server_close_code >= 0
              ? "closed with " + std::to_string(stats_.server_close_code) + " before the summary"
              : "read: " + ec.message();
      end(clock_type::now());
    }
    finish();
  }

  // e.g. 404 from a server without the stream: its status and problem
  void declined() {
    stats_.transport_error = "handshake declined: HTTP " + std::to_string(response_.result_int()) +
                             " " + response_.body().substr(0, 300);
    fail("handshake", websocket::error::upgrade_declined);
  }

  void fail(const char* what, beast::error_code ec) {
    if (!ended_ && stats_.transport_error.empty()) {
      stats_.transport_error = std::string(what) + ": " + ec.message();
    }
    end(clock_type::now());
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().close(ignored);
    finish();
  }

  void finish() {
    closed_ = true;
    timer_.cancel();
  }

  websocket::stream<beast::tcp_stream> ws_;
  websocket::response_type response_;  // of the handshake
  beast::flat_buffer buffer_;
  asio::steady_timer timer_;  // stop, then the wait for the summary or the close
  client_config config_;
  window& window_;
  client_stats stats_;
  std::string writing_;
  std::optional<std::string> queued_;
  double t_first_ = 0.0;
  bool write_in_flight_ = false;
  bool close_pending_ = false;
  bool closing_ = false;  // the client has sent its close
  bool ended_ = false;
  bool closed_ = false;
};

// ---- options ---------------------------------------------------------------

struct options {
  std::string host = "127.0.0.1";
  unsigned short port = 0;
  int server_pid = 0;
  std::string scenario = "throughput";
  int clients = 0;               // 0: 1 (throughput) or 200 (fanout)
  int agents = 0;                // 0: 100 or 6
  double seconds = -1.0;         // < 0: 5 (throughput) or the whole run (fanout)
  std::string fps;               // "": "max" or 30
  std::string speed;             // "": "max" or 1
  double duration = 0.0;         // 0: 100 or 10 simulated seconds
  double sample_interval = 0.0;  // 0: 0.001 or 1/30
  long seed = 1;
  std::string parser = "scan";
};

void define(CLI::App& app, options& o) {
  app.add_option("--host", o.host, "server address")->capture_default_str();
  app.add_option("--port", o.port, "server port")->required();
  app.add_option("--server-pid", o.server_pid, "pid of the server, for its CPU and RSS");
  app.add_option("--scenario", o.scenario, "throughput or fanout")
      ->check(CLI::IsMember({"throughput", "fanout"}))
      ->capture_default_str();
  app.add_option("--clients", o.clients, "streams at once (default 1 / 200)")
      ->check(CLI::Range(1, 100000));
  app.add_option("--agents", o.agents, "n of each simulation (default 100 / 6)")
      ->check(CLI::Range(2, 100000));
  app.add_option("--seconds", o.seconds,
                 "send stop this long after the first frame; 0: never (default 5 / 0)");
  app.add_option("--fps", o.fps, "frames per second, or max (default max / 30)");
  app.add_option("--speed", o.speed, "simulated s per wall s, or max (default max / 1)");
  app.add_option("--duration", o.duration, "simulated seconds (default 100 / 10)")
      ->check(CLI::PositiveNumber);
  app.add_option("--sample-interval", o.sample_interval, "simulated s (default 0.001 / 1/30)")
      ->check(CLI::PositiveNumber);
  app.add_option("--seed", o.seed, "seed of the first client's random start")
      ->capture_default_str();
  app.add_option("--parser", o.parser, "scan (a few substring searches) or full (nlohmann)")
      ->check(CLI::IsMember({"scan", "full"}))
      ->capture_default_str();
}

void resolve_defaults(options& o) {
  const bool throughput = o.scenario == "throughput";
  if (o.clients == 0) o.clients = throughput ? 1 : 200;
  if (o.agents == 0) o.agents = throughput ? 100 : 6;
  if (o.seconds < 0.0) o.seconds = throughput ? 5.0 : 0.0;
  if (o.fps.empty()) o.fps = throughput ? "max" : "30";
  if (o.speed.empty()) o.speed = throughput ? "max" : "1";
  if (o.duration == 0.0) o.duration = throughput ? 100.0 : 10.0;
  if (o.sample_interval == 0.0) o.sample_interval = throughput ? 0.001 : 1.0 / 30.0;
}

// "max" or a positive number; throws CLI::ValidationError otherwise
std::optional<double> rate(const std::string& text, const std::string& name) {
  if (text == "max") return std::nullopt;
  double value = 0.0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc{} || end != text.data() + text.size() || !(value > 0.0)) {
    throw CLI::ValidationError(name, "a positive number or max: " + text);
  }
  return value;
}

json rate_json(const std::optional<double>& r) { return r ? json(*r) : json("max"); }

std::string start_message(const options& o, long seed) {
  const json simulation = {
      {"transform", {{"kind", "jacobi"}, {"n", o.agents}}},
      {"formation", {{"shape", {{"kind", "regular_polygon"}, {"n", o.agents}, {"side", 1.5}}}}},
      {"avoidance", {{"detection_radius", 1}, {"avoidance_radius", 0.4}}},
      {"initial", {{"random", {{"seed", seed}, {"radius", 10}}}}},
      {"duration", o.duration},
      {"sample_interval", o.sample_interval}};
  return json{{"type", "start"},
              {"simulation", simulation},
              {"fps", rate_json(rate(o.fps, "--fps"))},
              {"speed", rate_json(rate(o.speed, "--speed"))}}
      .dump();
}

// ---- report ----------------------------------------------------------------

struct totals {
  long frames = 0;
  long long bytes = 0;
  long dropped = 0;
  int summaries = 0;
  std::map<int, int> close_codes;  // the server's close code -> streams closed with it
  int transport_errors = 0;
  int problems = 0;
  std::map<std::string, int> errors;  // text of a connection or server error -> streams
  std::vector<double> lateness;       // sorted
  std::string first_summary;          // of the first client that had one
  double frame_span = 0.0;            // first frame of any client to last frame of any
};

totals add_up(const std::vector<std::shared_ptr<stream_client>>& clients) {
  totals t;
  std::optional<clock_type::time_point> first, last;
  for (const auto& c : clients) {
    const client_stats& s = c->stats();
    if (s.frames > 0) {
      first = first ? std::min(*first, s.first_frame) : s.first_frame;
      last = last ? std::max(*last, s.last_frame) : s.last_frame;
    }
    t.frames += s.frames;
    t.bytes += s.bytes;
    t.dropped += s.dropped;
    t.summaries += s.summary ? 1 : 0;
    if (t.first_summary.empty()) t.first_summary = s.summary_text;
    if (s.server_close_code >= 0) ++t.close_codes[s.server_close_code];
    for (const std::string* e : {&s.transport_error, &s.problem}) {
      if (!e->empty()) ++t.errors[e->substr(0, 400)];
    }
    t.transport_errors += s.transport_error.empty() ? 0 : 1;
    t.problems += s.problem.empty() ? 0 : 1;
    t.lateness.insert(t.lateness.end(), s.lateness.begin(), s.lateness.end());
  }
  std::sort(t.lateness.begin(), t.lateness.end());
  if (first) t.frame_span = seconds_between(*first, *last);
  return t;
}

double percentile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(sorted.size())));
  return sorted[std::clamp<std::size_t>(rank, 1, sorted.size()) - 1];
}

std::string fixed(double v, int digits) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(digits) << v;
  return out.str();
}

std::string core_percent(const std::optional<double>& v) {
  return v ? fixed(*v, 0) + " % of one core" : "n/a";
}

json nullable(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

json close_codes_json(const totals& t) {
  json codes = json::object();
  for (const auto& [code, count] : t.close_codes) codes[std::to_string(code)] = count;
  return codes;
}

// the most frequent first: 200 clients tend to fail alike
std::vector<std::pair<int, std::string>> error_kinds(const totals& t) {
  std::vector<std::pair<int, std::string>> kinds;
  for (const auto& [text, count] : t.errors) kinds.emplace_back(count, text);
  std::sort(kinds.begin(), kinds.end(), std::greater<>());
  if (kinds.size() > 5) kinds.resize(5);
  return kinds;
}

json error_kinds_json(const totals& t) {
  json kinds = json::array();
  for (const auto& [count, text] : error_kinds(t)) {
    kinds.push_back({{"count", count}, {"error", text}});
  }
  return kinds;
}

json common_json(const options& o, const totals& t, const window& w) {
  return {{"scenario", o.scenario},
          {"clients", o.clients},
          {"agents", o.agents},
          {"fps", rate_json(rate(o.fps, "--fps"))},
          {"speed", rate_json(rate(o.speed, "--speed"))},
          {"sample_interval", o.sample_interval},
          {"parser", o.parser},
          {"window_s", w.seconds()},
          {"frames", t.frames},
          {"dropped", t.dropped},
          {"summaries", t.summaries},
          {"server_close_codes", close_codes_json(t)},
          {"transport_errors", t.transport_errors},
          {"server_errors", t.problems},
          {"error_kinds", error_kinds_json(t)},
          {"server_cpu_percent", nullable(w.server_cpu())},
          {"server_max_rss_mb", nullable(w.server_max_rss_mb())},
          {"client_cpu_percent", nullable(w.client_cpu())}};
}

void print_common(const options& o, const totals& t, const window& w) {
  std::cout << "  dropped:     " << t.dropped << " frames (sum of \"dropped\")\n"
            << "  summaries:   " << t.summaries << " of " << o.clients
            << "; closed by the server: ";
  const char* separator = "";
  for (const auto& [code, count] : t.close_codes) {
    std::cout << std::exchange(separator, ", ") << count << " with " << code;
  }
  std::cout << (t.close_codes.empty() ? "none\n" : "\n") << "  errors:      " << t.transport_errors
            << " connection, " << t.problems << " server\n";
  for (const auto& [count, text] : error_kinds(t)) {
    std::cout << "    " << count << "x " << text << "\n";
  }
  const auto rss = w.server_max_rss_mb();
  std::cout << "  server:      CPU " << core_percent(w.server_cpu()) << ", max RSS "
            << (rss ? fixed(*rss, 1) + " MB" : "n/a") << "\n"
            << "  client:      CPU " << core_percent(w.client_cpu()) << " (" << o.parser
            << " parser)\n";
}

void report_throughput(const options& o, const totals& t, const window& w) {
  const double span = t.frame_span;
  const double fps = span > 0.0 ? static_cast<double>(t.frames - 1) / span : 0.0;
  const double per_frame =
      t.frames > 0 ? static_cast<double>(t.bytes) / static_cast<double>(t.frames) : 0.0;
  const double mb_per_s = fps * per_frame / 1e6;
  std::cout << "== throughput: clients " << o.clients << ", n = " << o.agents << ", fps " << o.fps
            << ", speed " << o.speed << ", sample interval " << o.sample_interval << " s\n"
            << "  frames:      " << t.frames << " in " << fixed(span, 2) << " s: " << fixed(fps, 0)
            << " frames/s (bar >= 2000: " << (fps >= 2000.0 ? "met" : "NOT met") << ")\n"
            << "  size:        " << fixed(per_frame, 0) << " bytes per frame (mean), "
            << fixed(mb_per_s, 1) << " MB/s\n";
  if (!t.first_summary.empty()) std::cout << "  summary:     " << t.first_summary << "\n";
  print_common(o, t, w);
  json r = common_json(o, t, w);
  r["frames_per_s"] = fps;
  r["bytes_per_frame"] = per_frame;
  r["mb_per_s"] = mb_per_s;
  r["bar_met"] = fps >= 2000.0;
  std::cout << "RESULT " << r.dump() << std::endl;
}

void report_fanout(const options& o, const totals& t, const window& w) {
  const auto fps = rate(o.fps, "--fps");
  const auto speed = rate(o.speed, "--speed");
  // on time: within one frame period (with fps "max": one sample interval)
  const double allowed = fps ? 1.0 / *fps : o.sample_interval / speed.value_or(1.0);
  const auto on_time_end = std::upper_bound(t.lateness.begin(), t.lateness.end(), allowed);
  const double on_time = t.lateness.empty()
                             ? 0.0
                             : 100.0 * static_cast<double>(on_time_end - t.lateness.begin()) /
                                   static_cast<double>(t.lateness.size());
  const double p50 = percentile(t.lateness, 0.5) * 1e3;
  const double p99 = percentile(t.lateness, 0.99) * 1e3;
  const double max = t.lateness.empty() ? 0.0 : t.lateness.back() * 1e3;
  std::cout << "== fanout: " << o.clients << " clients on one thread, n = " << o.agents << ", fps "
            << o.fps << ", speed " << o.speed << "\n"
            << "  frames:      " << t.frames << " in " << fixed(w.seconds(), 2) << " s\n";
  if (!speed || t.lateness.empty()) {
    std::cout << "  on time:     n/a (" << (speed ? "no frames" : "speed max has no clock")
              << ")\n";
  } else {
    std::cout << "  on time:     " << fixed(on_time, 2) << " % within " << fixed(allowed * 1e3, 1)
              << " ms (bar >= 99 %: " << (on_time >= 99.0 ? "met" : "NOT met") << ")\n"
              << "  lateness:    p50 " << fixed(p50, 2) << " ms, p99 " << fixed(p99, 2)
              << " ms, max " << fixed(max, 2) << " ms\n";
  }
  print_common(o, t, w);
  json r = common_json(o, t, w);
  if (speed && !t.lateness.empty()) {
    r["on_time_percent"] = on_time;
    r["lateness_ms"] = {{"p50", p50}, {"p99", p99}, {"max", max}};
  }
  r["bar_met"] = speed && !t.lateness.empty() && on_time >= 99.0;
  std::cout << "RESULT " << r.dump() << std::endl;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"stream_load: load on formation-server's WebSocket stream", "stream_load"};
  options o;
  define(app, o);
  CLI11_PARSE(app, argc, argv);
  resolve_defaults(o);
  try {
    asio::io_context io{1};  // one thread: the hint spares Asio its locks
    const tcp::endpoint endpoint(asio::ip::make_address(o.host), o.port);
    window w(o.server_pid, o.clients);
    std::vector<std::shared_ptr<stream_client>> clients;
    for (int k = 0; k < o.clients; ++k) {
      client_config c{endpoint,
                      o.host + ":" + std::to_string(o.port),
                      start_message(o, o.seed + k),
                      rate(o.speed, "--speed"),
                      o.seconds,
                      o.parser == "full"};
      clients.push_back(std::make_shared<stream_client>(io, std::move(c), w));
      clients.back()->start();
    }
    io.run();
    const totals t = add_up(clients);
    if (o.scenario == "throughput") {
      report_throughput(o, t, w);
    } else {
      report_fanout(o, t, w);
    }
    return t.frames > 0 && t.transport_errors == 0 && t.problems == 0 ? 0 : 1;
  } catch (const CLI::Error& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "stream_load: " << e.what() << "\n";
    return 2;
  }
}
