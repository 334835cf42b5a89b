// libFuzzer target: bytes of an HTTP/1.1 connection -> the responses. The
// bytes go through Beast's request parser synchronously (no socket), each
// complete request becomes an api::request as the session builds it
// (server/src/http_session.cpp, answer()) after the session's gate
// (request_gate.hpp), and is handled by a service over an
// in-memory store with small limits, and every response is checked
// (fuzz_check.hpp) and written out as the session would. Up to
// max_requests requests are read from one input, so that a POST can be
// followed by requests on what it created: "$id" in a target or a body
// stands for the id of the last resource created (ids are random).
#include <unistd.h>

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>

#include "formation/api/problem.hpp"
#include "formation/api/service.hpp"
#include "formation/api/sqlite_store.hpp"
#include "formation/api/store.hpp"
#include "fuzz_check.hpp"
#include "request_gate.hpp"

namespace {

namespace beast = boost::beast;
namespace http = beast::http;
using namespace formation;

constexpr int max_requests = 4;
constexpr std::uint32_t header_limit = 4096;
// Served by no route, kept beside the web root: no answer may contain it.
constexpr std::string_view outside_marker = "formation-fuzz-outside-the-web-root";

api::limits fuzz_limits() {
  api::limits l;
  l.max_agents = 8;
  l.max_body_bytes = 16 << 10;
  l.max_steps = 20'000;
  l.max_samples = 200;
  l.max_concurrent_simulations = 1;
  l.sync_budget_ms = 200;
  l.page_size = 5;
  return l;
}

void write_file(const std::filesystem::path& p, std::string_view text) {
  std::ofstream(p, std::ios::binary) << text;
}

// <tmp>/formation-fuzz-<pid>: web/ is the web root (index.html, app.js);
// beside it, a file and a directory whose name extends the root's hold the
// marker. Never destroyed, so that the exit handler can still remove it.
const std::filesystem::path& sandbox() {
  static const auto* base = [] {
    auto* p = new std::filesystem::path(std::filesystem::temp_directory_path() /
                                        ("formation-fuzz-" + std::to_string(::getpid())));
    std::filesystem::create_directories(*p / "web");
    std::filesystem::create_directories(*p / "web-private");
    write_file(*p / "web" / "index.html", "<!doctype html><title>viewer</title>");
    write_file(*p / "web" / "app.js", "console.log('viewer');");
    write_file(*p / "secret.txt", outside_marker);
    write_file(*p / "web-private" / "secret.txt", outside_marker);
    std::atexit([] {
      std::error_code ignored;
      std::filesystem::remove_all(sandbox(), ignored);
    });
    return p;
  }();
  return *base;
}

void substitute_id(std::string& s, const std::string& id) {
  if (id.empty()) return;
  for (std::size_t at = s.find("$id"); at != std::string::npos;
       at = s.find("$id", at + id.size())) {
    s.replace(at, 3, id);
  }
}

// The stream endpoints are upgraded (or refused with 426) by the session
// before the service sees them.
bool is_stream_endpoint(const std::string& target) {
  const std::string path = api::split(target).path;
  return path == "/api/v1/stream" || path == "/foxglove" ||
         (path.starts_with("/api/v1/simulations/") && path.ends_with("/stream"));
}

// The response as the session writes it (to_beast there), read back by
// Beast's response parser: it must be one well-formed message, exactly.
void write_and_reread(api::response r, unsigned version) {
  http::response<http::string_body> out{static_cast<http::status>(r.status), version};
  out.set(http::field::server, "formation-server");
  if (!r.content_type.empty()) out.set(http::field::content_type, r.content_type);
  for (const auto& [name, value] : r.headers) out.set(name, value);
  out.body() = std::move(r.body);
  out.prepare_payload();
  if (out.result() == http::status::not_modified) out.erase(http::field::content_length);
  std::ostringstream wire;
  wire << out;
  const std::string bytes = wire.str();
  http::response_parser<http::string_body> back;
  back.eager(true);
  back.body_limit(bytes.size());
  beast::error_code ec;
  const std::size_t used = back.put(boost::asio::buffer(bytes), ec);
  if (ec || !back.is_done() || used != bytes.size()) {
    fuzz::finding("the written response does not read back as one message (" + ec.message() + ")");
  }
}

// One request from the front of `rest` (consumed), or none when the bytes
// end or are malformed (the session answers 400/413/431 and closes).
std::optional<http::request<http::string_body>> next_request(std::string_view& rest,
                                                             std::size_t body_limit) {
  http::request_parser<http::string_body> parser;
  parser.header_limit(header_limit);
  parser.body_limit(body_limit);
  parser.eager(true);
  beast::error_code ec;
  while (!parser.is_done()) {
    const std::size_t used = parser.put(boost::asio::buffer(rest.data(), rest.size()), ec);
    rest.remove_prefix(used);
    if (ec == http::error::need_more && used > 0 && !rest.empty()) {
      ec = {};
      continue;
    }
    if (ec == http::error::need_more) {
      ec = {};
      parser.put_eof(ec);
    }
    if (ec) return std::nullopt;
    if (!parser.is_done()) return std::nullopt;
  }
  return parser.release();
}

// The gate the session runs on every header (server/src/request_gate.hpp):
// the loopback names, the route table's methods, no token.
server::access_policy fuzz_policy(const api::service& service) {
  server::access_policy p;
  p.allowed_hosts = {"localhost", "127.0.0.1", "::1"};
  for (const api::route& r : service.routes().routes()) p.implemented_methods.insert(r.method);
  p.implemented_methods.insert("HEAD");
  return p;
}

bool carries_body(http::verb method) {
  return method == http::verb::post || method == http::verb::put;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  api::sqlite_store db(":memory:");
  api::service service(db, fuzz_limits());
  service.serve_files(sandbox() / "web");
  service.routes().on_internal_error = [](const std::string& cause) {
    fuzz::finding("500 from an unexpected exception: " + cause);
  };
  // FUZZ_TRACE=1 prints each request and its status (to read an input).
  static const bool trace = std::getenv("FUZZ_TRACE") != nullptr;
  const server::access_policy policy = fuzz_policy(service);
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  std::string_view rest = input;
  std::string last_id;
  for (int k = 0; k < max_requests && !rest.empty(); ++k) {
    auto request = next_request(rest, service.bounds().max_body_bytes);
    if (!request) break;
    // The session's checks before the body (411) and before the service.
    if (carries_body(request->method()) && !request->has_content_length() && !request->chunked()) {
      break;
    }
    const auto verdict = server::admit(*request, policy, nullptr);
    if (const auto* no = std::get_if<server::refusal>(&verdict)) {
      // refused before routing: a problem, and the connection closes
      fuzz::check_response(
          api::problem_response(api::api_error(no->status, no->slug, no->title, no->detail)));
      break;
    }
    const bool head = request->method() == http::verb::head;
    api::request call{head ? "GET" : std::string(request->method_string()),
                      std::get<server::admitted>(verdict).target,
                      std::string((*request)[http::field::content_type]),
                      std::move(request->body()),
                      std::string((*request)[http::field::if_none_match])};
    substitute_id(call.target, last_id);
    substitute_id(call.body, last_id);
    if (is_stream_endpoint(call.target)) break;
    api::response r = service.handle(call);
    try {  // a body in pieces (a trajectory) is read as the session reads it
      r.body = api::whole_body(r);
    } catch (const std::exception& e) {
      fuzz::finding(std::string("reading a body in pieces threw: ") + e.what());
    }
    if (trace)
      std::fprintf(stderr, "%s %s -> %d\n", call.method.c_str(), call.target.c_str(), r.status);
    fuzz::check_response(r);
    // An answer may quote the request (a problem's detail names the bad
    // Content-Type, for one), and libFuzzer learns the marker from this very
    // comparison: only an input without it proves a file was served.
    if (r.body.find(outside_marker) != std::string::npos &&
        input.find(outside_marker) == std::string_view::npos) {
      fuzz::finding("a file outside the web root was served for " + call.target);
    }
    for (const auto& [name, value] : r.headers) {
      if (name == "Location") last_id = value.substr(value.rfind('/') + 1);
    }
    write_and_reread(std::move(r), request->version());
    if (!request->keep_alive()) break;
  }
  return 0;
}
