#pragma once
// What a request's header must pass before it is routed, in this order:
// framing (RFC 9112 §6), the target and Host (RFC 9112 §3.2), the method
// (RFC 9110 §9.1), the Host allow-list, the bearer token, and, for a
// WebSocket upgrade, the Origin. Pure functions of the header and the
// policy, with no sockets, so that tests and the fuzzer call them directly.
#include <boost/beast/http/message.hpp>
#include <functional>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

namespace formation::server {

struct access_policy {
  std::string token;  // empty: no authentication
  // Host names (lower case, IPv6 without brackets) a request may name; "*"
  // or an empty list: any.
  std::vector<std::string> allowed_hosts;
  // Origins ("http://host:port", lower case) other than the server's own
  // that may open WebSockets and get CORS headers; "*": any.
  std::vector<std::string> allowed_origins;
  // Methods some route implements (with HEAD); others are 501.
  std::set<std::string, std::less<>> implemented_methods;
};

struct refusal {
  int status = 400;
  std::string slug;
  std::string title;
  std::string detail;
  std::vector<std::pair<std::string, std::string>> headers = {};
};

// A request that passed: its target in origin form and the authority it
// names (the Host field, or an absolute-form target's authority).
struct admitted {
  std::string target;
  std::string authority;
};

using request_header = boost::beast::http::request_header<>;

// Transfer-Encoding: a final coding other than chunked, chunked twice, or
// any coding on HTTP/1.0 is a 400; a coding before a final chunked is a 501.
[[nodiscard]] std::optional<refusal> check_framing(const request_header& h);

// One Host (none is allowed on HTTP/1.0 only); an absolute-form target's
// authority stands for it. Asterisk and authority forms are 501 (no OPTIONS *
// and no CONNECT here).
[[nodiscard]] std::variant<admitted, refusal> resolve_target(const request_header& h);

[[nodiscard]] std::optional<refusal> check_method(const request_header& h,
                                                  const access_policy& policy);

// The host part of an authority: "Example.org:80" → "example.org",
// "[::1]:8080" → "::1".
[[nodiscard]] std::string host_of(std::string_view authority);

[[nodiscard]] std::optional<refusal> check_host(const admitted& a, const access_policy& policy);

// The token from "Authorization: Bearer …", or, for a WebSocket upgrade,
// the target's ?token= (browsers cannot set headers on a WebSocket).
// `open` paths (liveness, the viewer's files) need none.
[[nodiscard]] std::optional<refusal> check_token(const request_header& h, const admitted& a,
                                                 const access_policy& policy, bool open);

// A WebSocket upgrade from a browser page of another origin (DNS rebinding,
// cross-site pages) is refused unless that origin is allowed.
[[nodiscard]] std::optional<refusal> check_origin(const request_header& h, const admitted& a,
                                                  const access_policy& policy);

// All of the above in order. `is_open(path)` says which paths need no token.
[[nodiscard]] std::variant<admitted, refusal> admit(
    const request_header& h, const access_policy& policy,
    const std::function<bool(std::string_view path)>& is_open);

// Equal without an early exit (the time does not tell how much matched).
[[nodiscard]] bool constant_time_equal(std::string_view a, std::string_view b) noexcept;

// target with the value of every token= query parameter replaced by
// "REDACTED", for the access log.
[[nodiscard]] std::string redacted(std::string_view target);

// The CORS headers of a response to a request from `origin` (empty: none).
[[nodiscard]] std::vector<std::pair<std::string, std::string>> cors_headers(
    std::string_view origin, const access_policy& policy);

}  // namespace formation::server
