// The request gate (server/src/request_gate.hpp) on headers parsed by Beast
// from raw bytes, as a connection would receive them.
#include "request_gate.hpp"

#include <gtest/gtest.h>

#include <boost/asio/buffer.hpp>
#include <boost/beast/http.hpp>

namespace formation::server {
namespace {

namespace http = boost::beast::http;

// The header of `raw` (which ends with the blank line), as Beast parses it.
http::request<http::empty_body> parsed(const std::string& raw) {
  http::request_parser<http::empty_body> parser;
  parser.eager(false);
  boost::beast::error_code ec;
  parser.put(boost::asio::buffer(raw), ec);
  EXPECT_FALSE(ec) << ec.message() << " in " << raw;
  EXPECT_TRUE(parser.is_header_done()) << raw;
  return parser.release();
}

access_policy open_policy() {
  access_policy p;
  p.implemented_methods = {"DELETE", "GET", "HEAD", "POST"};
  return p;
}

const auto never_open = [](std::string_view) { return false; };

int status_of(const std::variant<admitted, refusal>& v) {
  return std::holds_alternative<refusal>(v) ? std::get<refusal>(v).status : 0;
}

int status_of(const std::string& raw, const access_policy& p = open_policy()) {
  return status_of(admit(parsed(raw), p, never_open));
}

TEST(request_gate, transfer_encoding_must_end_in_chunked) {
  EXPECT_EQ(status_of("POST /a HTTP/1.1\r\nHost: h\r\nTransfer-Encoding: chunked\r\n\r\n"), 0);
  EXPECT_EQ(status_of("POST /a HTTP/1.1\r\nHost: h\r\nTransfer-Encoding: Chunked\r\n\r\n"), 0);
  EXPECT_EQ(status_of("POST /a HTTP/1.1\r\nHost: h\r\nTransfer-Encoding: gzip\r\n\r\n"), 400);
  EXPECT_EQ(status_of("GET /a HTTP/1.1\r\nHost: h\r\nTransfer-Encoding: identity\r\n\r\n"), 400);
  EXPECT_EQ(status_of("POST /a HTTP/1.1\r\nHost: h\r\nTransfer-Encoding: chunked, gzip\r\n\r\n"),
            400);
  // a coding this server does not implement before the final chunked
  EXPECT_EQ(status_of("POST /a HTTP/1.1\r\nHost: h\r\nTransfer-Encoding: gzip, chunked\r\n\r\n"),
            501);
  // lines combine into one list
  EXPECT_EQ(status_of("POST /a HTTP/1.1\r\nHost: h\r\nTransfer-Encoding: gzip\r\n"
                      "Transfer-Encoding: chunked\r\n\r\n"),
            501);
  EXPECT_EQ(status_of("POST /a HTTP/1.0\r\nTransfer-Encoding: chunked\r\n\r\n"), 400);
}

TEST(request_gate, host_once_and_required_on_http_1_1) {
  EXPECT_EQ(status_of("GET /a HTTP/1.1\r\n\r\n"), 400);
  EXPECT_EQ(status_of("GET /a HTTP/1.1\r\nHost: a\r\nHost: a\r\n\r\n"), 400);
  EXPECT_EQ(status_of("GET /a HTTP/1.0\r\nHost: a\r\nHost: b\r\n\r\n"), 400);
  EXPECT_EQ(status_of("GET /a HTTP/1.0\r\n\r\n"), 0);
  EXPECT_EQ(status_of("GET /a HTTP/1.1\r\nHost: a b\r\n\r\n"), 400);
  EXPECT_EQ(status_of("GET /a HTTP/1.1\r\nHost: [::1]:8080\r\n\r\n"), 0);
  EXPECT_EQ(status_of("GET /a HTTP/1.1\r\nHost: h:99999999\r\n\r\n"), 400);
}

TEST(request_gate, absolute_form_authority_stands_for_host) {
  const auto v = admit(parsed("GET http://Example.org:81/x/y?q=1 HTTP/1.1\r\nHost: other\r\n\r\n"),
                       open_policy(), never_open);
  ASSERT_TRUE(std::holds_alternative<admitted>(v));
  EXPECT_EQ(std::get<admitted>(v).target, "/x/y?q=1");
  EXPECT_EQ(std::get<admitted>(v).authority, "Example.org:81");
  const auto bare =
      admit(parsed("GET http://h?q HTTP/1.1\r\nHost: h\r\n\r\n"), open_policy(), never_open);
  ASSERT_TRUE(std::holds_alternative<admitted>(bare));
  EXPECT_EQ(std::get<admitted>(bare).target, "/?q");
  EXPECT_EQ(status_of("GET ftp://h/x HTTP/1.1\r\nHost: h\r\n\r\n"), 400);
  EXPECT_EQ(status_of("GET x/y HTTP/1.1\r\nHost: h\r\n\r\n"), 400);
}

TEST(request_gate, methods_implemented_nowhere_are_501) {
  EXPECT_EQ(status_of("TRACE / HTTP/1.1\r\nHost: h\r\n\r\n"), 501);
  EXPECT_EQ(status_of("CONNECT h:443 HTTP/1.1\r\nHost: h:443\r\n\r\n"), 501);
  EXPECT_EQ(status_of("PATCH /a HTTP/1.1\r\nHost: h\r\n\r\n"), 501);
  EXPECT_EQ(status_of("BREW /pot HTTP/1.1\r\nHost: h\r\n\r\n"), 501);
  EXPECT_EQ(status_of("DELETE /a HTTP/1.1\r\nHost: h\r\n\r\n"), 0);
}

TEST(request_gate, host_allow_list) {
  access_policy p = open_policy();
  p.allowed_hosts = {"localhost", "127.0.0.1", "::1"};
  EXPECT_EQ(status_of("GET / HTTP/1.1\r\nHost: LocalHost:8080\r\n\r\n", p), 0);
  EXPECT_EQ(status_of("GET / HTTP/1.1\r\nHost: [::1]:1\r\n\r\n", p), 0);
  EXPECT_EQ(status_of("GET / HTTP/1.1\r\nHost: attacker.example:8080\r\n\r\n", p), 421);
  EXPECT_EQ(status_of("GET http://attacker.example/ HTTP/1.1\r\nHost: localhost\r\n\r\n", p), 421);
  p.allowed_hosts.push_back("*");
  EXPECT_EQ(status_of("GET / HTTP/1.1\r\nHost: attacker.example\r\n\r\n", p), 0);
}

TEST(request_gate, bearer_token) {
  access_policy p = open_policy();
  p.token = "0123456789abcdef-secret";
  EXPECT_EQ(status_of("GET /api/v1/transforms HTTP/1.1\r\nHost: h\r\n\r\n", p), 401);
  EXPECT_EQ(status_of("GET /api/v1/transforms HTTP/1.1\r\nHost: h\r\n"
                      "Authorization: Bearer 0123456789abcdef-secret\r\n\r\n",
                      p),
            0);
  EXPECT_EQ(status_of("GET /api/v1/transforms HTTP/1.1\r\nHost: h\r\n"
                      "Authorization: bearer   0123456789abcdef-secret\r\n\r\n",
                      p),
            0);
  EXPECT_EQ(status_of("GET /api/v1/transforms HTTP/1.1\r\nHost: h\r\n"
                      "Authorization: Bearer 0123456789abcdef-secreT\r\n\r\n",
                      p),
            401);
  // a query token is for WebSocket upgrades only
  EXPECT_EQ(status_of("GET /api/v1/transforms?token=0123456789abcdef-secret HTTP/1.1\r\n"
                      "Host: h\r\n\r\n",
                      p),
            401);
  EXPECT_EQ(status_of("GET /api/v1/stream?token=0123456789abcdef-secret HTTP/1.1\r\nHost: h\r\n"
                      "Upgrade: websocket\r\nConnection: Upgrade\r\n\r\n",
                      p),
            0);
  const auto refused = admit(parsed("GET /a HTTP/1.1\r\nHost: h\r\n\r\n"), p, never_open);
  ASSERT_TRUE(std::holds_alternative<refusal>(refused));
  ASSERT_EQ(std::get<refusal>(refused).headers.size(), 1U);
  EXPECT_EQ(std::get<refusal>(refused).headers[0].first, "WWW-Authenticate");
  EXPECT_EQ(std::get<refusal>(refused).detail.find("secret"), std::string::npos);
  const auto open = [](std::string_view path) { return path == "/healthz"; };
  EXPECT_EQ(status_of(admit(parsed("GET /healthz HTTP/1.1\r\nHost: h\r\n\r\n"), p, open)), 0);
}

TEST(request_gate, websocket_origin) {
  const std::string upgrade =
      "GET /api/v1/stream HTTP/1.1\r\nHost: 127.0.0.1:8080\r\nUpgrade: websocket\r\n"
      "Connection: Upgrade\r\n";
  EXPECT_EQ(status_of(upgrade + "\r\n"), 0);  // not a browser
  EXPECT_EQ(status_of(upgrade + "Origin: http://127.0.0.1:8080\r\n\r\n"), 0);
  EXPECT_EQ(status_of(upgrade + "Origin: http://evil.example\r\n\r\n"), 403);
  EXPECT_EQ(status_of(upgrade + "Origin: null\r\n\r\n"), 403);
  EXPECT_EQ(status_of(upgrade + "Origin: http://127.0.0.1:8081\r\n\r\n"), 403);
  access_policy p = open_policy();
  p.allowed_origins = {"http://viewer.example"};
  EXPECT_EQ(status_of(upgrade + "Origin: http://Viewer.example\r\n\r\n", p), 0);
  // plain requests carry no Origin check (CORS decides what a page may read)
  EXPECT_EQ(status_of("GET /a HTTP/1.1\r\nHost: h\r\nOrigin: http://evil.example\r\n\r\n"), 0);
}

TEST(request_gate, default_ports_are_the_same_origin) {
  EXPECT_EQ(status_of("GET /api/v1/stream HTTP/1.1\r\nHost: example.org\r\nUpgrade: websocket\r\n"
                      "Connection: Upgrade\r\nOrigin: http://example.org:80\r\n\r\n"),
            0);
}

TEST(request_gate, constant_time_equal) {
  EXPECT_TRUE(constant_time_equal("abc", "abc"));
  EXPECT_FALSE(constant_time_equal("abc", "abd"));
  EXPECT_FALSE(constant_time_equal("abc", "abcd"));
  EXPECT_FALSE(constant_time_equal("", "a"));
  EXPECT_TRUE(constant_time_equal("", ""));
}

TEST(request_gate, redacted_hides_every_token) {
  EXPECT_EQ(redacted("/api/v1/stream?token=s3cret&speed=2"),
            "/api/v1/stream?token=REDACTED&speed=2");
  EXPECT_EQ(redacted("/x?a=1&%74oken=s&token"), "/x?a=1&%74oken=REDACTED&token=REDACTED");
  EXPECT_EQ(redacted("/x"), "/x");
}

TEST(request_gate, cors_only_for_listed_origins) {
  access_policy p = open_policy();
  EXPECT_TRUE(cors_headers("http://a.example", p).empty());
  p.allowed_origins = {"http://a.example"};
  EXPECT_TRUE(cors_headers("http://b.example", p).empty());
  const auto h = cors_headers("http://a.example", p);
  ASSERT_EQ(h.size(), 2U);
  EXPECT_EQ(h[0].second, "http://a.example");
}

}  // namespace
}  // namespace formation::server
