#include "request_gate.hpp"

#include <algorithm>
#include <boost/beast/core/string.hpp>
#include <cctype>

#include "formation/api/http_types.hpp"

namespace formation::server {
namespace {

namespace http = boost::beast::http;
using boost::beast::iequals;

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string_view trimmed(std::string_view s) {
  const auto blank = [](char c) { return c == ' ' || c == '\t'; };
  while (!s.empty() && blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && blank(s.back())) s.remove_suffix(1);
  return s;
}

refusal bad_request(std::string detail) {
  return {400, "malformed-request", "Bad Request", std::move(detail)};
}

// The codings of every Transfer-Encoding field line, in order, lower case,
// without parameters (RFC 9112 §6.1, RFC 9110 §5.3: lines combine as a list).
std::vector<std::string> transfer_codings(const request_header& h) {
  std::vector<std::string> out;
  for (const auto& f : h) {
    if (f.name() != http::field::transfer_encoding) continue;
    std::string_view rest = f.value();
    while (true) {
      const std::size_t comma = rest.find(',');
      std::string_view item = trimmed(rest.substr(0, comma));
      item = trimmed(item.substr(0, item.find(';')));
      if (!item.empty()) out.push_back(lower(item));
      if (comma == std::string_view::npos) break;
      rest.remove_prefix(comma + 1);
    }
  }
  return out;
}

// reg-name, IPv4 or [IP-literal], then an optional :port (RFC 3986 §3.2).
bool valid_authority(std::string_view a) {
  if (a.empty()) return false;
  std::string_view host = a;
  std::string_view port;
  if (a.front() == '[') {
    const std::size_t close = a.find(']');
    if (close == std::string_view::npos) return false;
    const std::string_view literal = a.substr(1, close - 1);
    if (literal.empty() || !std::all_of(literal.begin(), literal.end(), [](char c) {
          return std::isxdigit(static_cast<unsigned char>(c)) || c == ':' || c == '.';
        })) {
      return false;
    }
    host = {};
    const std::string_view after = a.substr(close + 1);
    if (!after.empty()) {
      if (after.front() != ':') return false;
      port = after.substr(1);
    }
  } else if (const std::size_t colon = a.rfind(':'); colon != std::string_view::npos) {
    host = a.substr(0, colon);
    port = a.substr(colon + 1);
    if (host.empty()) return false;
  }
  const auto host_char = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) ||
           std::string_view("-._~!$&'()*+,;=%").find(c) != std::string_view::npos;
  };
  if (!std::all_of(host.begin(), host.end(), host_char)) return false;
  return port.size() <= 5 && std::all_of(port.begin(), port.end(), [](char c) {
           return std::isdigit(static_cast<unsigned char>(c));
         });
}

bool is_websocket_upgrade(const request_header& h) {
  return iequals(trimmed(h[http::field::upgrade]), "websocket");
}

bool listed(const std::vector<std::string>& list, const std::string& value) {
  return std::find(list.begin(), list.end(), "*") != list.end() ||
         std::find(list.begin(), list.end(), value) != list.end();
}

// "http://Example.org:80" → "example.org" (default ports dropped), for
// comparing an Origin with the Host.
std::string normalized_authority(std::string_view scheme, std::string_view authority) {
  std::string a = lower(authority);
  const std::string default_port = scheme == "https" ? ":443" : ":80";
  if (a.ends_with(default_port)) a.resize(a.size() - default_port.size());
  return a;
}

}  // namespace

std::optional<refusal> check_framing(const request_header& h) {
  const std::vector<std::string> codings = transfer_codings(h);
  if (codings.empty()) {
    if (h.count(http::field::transfer_encoding) > 0) {
      return bad_request("Transfer-Encoding names no transfer coding");
    }
    return std::nullopt;
  }
  if (h.version() < 11) {
    return bad_request("Transfer-Encoding is not allowed in an HTTP/1.0 request");
  }
  if (codings.back() != "chunked") {
    return bad_request("the final transfer coding must be chunked, got \"" + codings.back() + "\"");
  }
  if (std::count(codings.begin(), codings.end(), "chunked") > 1) {
    return bad_request("chunked is applied more than once");
  }
  if (codings.size() > 1) {
    return refusal{501, "not-implemented", "Not Implemented",
                   "the transfer coding \"" + codings.front() + "\" is not implemented"};
  }
  return std::nullopt;
}

std::variant<admitted, refusal> resolve_target(const request_header& h) {
  const std::size_t hosts = h.count(http::field::host);
  if (hosts > 1) return bad_request("the request has more than one Host");
  const std::string_view target = h.target();
  const std::string_view host = trimmed(h[http::field::host]);
  if (!target.starts_with('/')) {
    if (const std::size_t scheme_end = target.find("://");
        scheme_end != std::string_view::npos && (iequals(target.substr(0, scheme_end), "http") ||
                                                 iequals(target.substr(0, scheme_end), "https"))) {
      // absolute form: its authority stands for Host (RFC 9112 §3.2.2)
      const std::string_view rest = target.substr(scheme_end + 3);
      const std::size_t end = rest.find_first_of("/?#");
      const std::string_view authority = rest.substr(0, end);
      if (!valid_authority(authority)) return bad_request("the target's authority is malformed");
      std::string path(end == std::string_view::npos ? "" : rest.substr(end));
      if (!path.starts_with('/')) path.insert(0, "/");
      return admitted{path, std::string(authority)};
    }
    if (h.method() != http::verb::connect && target != "*") {
      return bad_request("the request target must be a path (or an absolute URI)");
    }
  }
  if (hosts == 0 && h.version() >= 11) return bad_request("an HTTP/1.1 request needs a Host");
  if (hosts == 1 && !valid_authority(host)) return bad_request("the Host is malformed");
  return admitted{std::string(target), std::string(host)};
}

std::optional<refusal> check_method(const request_header& h, const access_policy& policy) {
  const std::string_view method = h.method_string();
  if (policy.implemented_methods.contains(method)) return std::nullopt;
  std::string allowed;
  for (const std::string& m : policy.implemented_methods)
    allowed += (allowed.empty() ? "" : ", ") + m;
  return refusal{
      501, "not-implemented", "Not Implemented",
      "the method " + std::string(method) + " is not implemented here; methods: " + allowed};
}

std::string host_of(std::string_view authority) {
  if (authority.starts_with('[')) {
    const std::size_t close = authority.find(']');
    return lower(authority.substr(1, close == std::string_view::npos ? close : close - 1));
  }
  return lower(authority.substr(0, authority.rfind(':')));
}

std::optional<refusal> check_host(const admitted& a, const access_policy& policy) {
  if (policy.allowed_hosts.empty() || a.authority.empty()) return std::nullopt;
  if (listed(policy.allowed_hosts, host_of(a.authority))) return std::nullopt;
  return refusal{421, "misdirected-request", "Misdirected Request",
                 "this server does not answer for the host \"" + host_of(a.authority) +
                     "\" (see --allow-host)"};
}

std::optional<refusal> check_token(const request_header& h, const admitted& a,
                                   const access_policy& policy, bool open) {
  if (policy.token.empty() || open) return std::nullopt;
  std::optional<std::string> given;
  const std::string_view authorization = trimmed(h[http::field::authorization]);
  if (authorization.size() > 7 && iequals(authorization.substr(0, 7), "bearer ")) {
    given = std::string(trimmed(authorization.substr(7)));
  } else if (is_websocket_upgrade(h)) {
    given = api::query_parameter(api::split(a.target).query, "token");
  }
  if (given && constant_time_equal(*given, policy.token)) return std::nullopt;
  const std::string challenge = given ? "Bearer realm=\"formation-server\", error=\"invalid_token\""
                                      : "Bearer realm=\"formation-server\"";
  return refusal{
      401,
      "unauthorized",
      "Unauthorized",
      given ? "the bearer token is not valid" : "this server needs Authorization: Bearer <token>",
      {{"WWW-Authenticate", challenge}}};
}

std::optional<refusal> check_origin(const request_header& h, const admitted& a,
                                    const access_policy& policy) {
  if (!is_websocket_upgrade(h) || h.count(http::field::origin) == 0) return std::nullopt;
  const std::string origin = lower(trimmed(h[http::field::origin]));
  if (listed(policy.allowed_origins, origin)) return std::nullopt;
  const std::size_t scheme_end = origin.find("://");
  if (scheme_end != std::string::npos) {
    const std::string scheme = origin.substr(0, scheme_end);
    if (normalized_authority(scheme, origin.substr(scheme_end + 3)) ==
        normalized_authority(scheme, a.authority)) {
      return std::nullopt;  // same origin: the viewer served by this server
    }
  }
  return refusal{
      403, "forbidden-origin", "Forbidden",
      "WebSockets from the origin \"" + origin + "\" are not allowed (see --allow-origin)"};
}

std::variant<admitted, refusal> admit(const request_header& h, const access_policy& policy,
                                      const std::function<bool(std::string_view path)>& is_open) {
  if (auto r = check_framing(h)) return *r;
  auto resolved = resolve_target(h);
  if (auto* r = std::get_if<refusal>(&resolved)) return *r;
  const admitted& a = std::get<admitted>(resolved);
  if (auto r = check_host(a, policy)) return *r;
  if (auto r = check_method(h, policy)) return *r;
  const bool open = is_open && is_open(api::split(a.target).path);
  if (auto r = check_token(h, a, policy, open)) return *r;
  if (auto r = check_origin(h, a, policy)) return *r;
  return resolved;
}

bool constant_time_equal(std::string_view a, std::string_view b) noexcept {
  const std::size_t n = std::max(a.size(), b.size());
  unsigned difference = a.size() == b.size() ? 0U : 1U;
  for (std::size_t i = 0; i < n; ++i) {
    const auto x = static_cast<unsigned char>(i < a.size() ? a[i] : 0);
    const auto y = static_cast<unsigned char>(i < b.size() ? b[i] : 0);
    difference |= static_cast<unsigned>(x ^ y);
  }
  return difference == 0;
}

std::string redacted(std::string_view target) {
  const std::size_t q = target.find('?');
  if (q == std::string_view::npos) return std::string(target);
  std::string out(target.substr(0, q + 1));
  std::string_view rest = target.substr(q + 1);
  bool first = true;
  while (true) {
    const std::size_t amp = rest.find('&');
    const std::string_view pair = rest.substr(0, amp);
    const std::size_t eq = pair.find('=');
    if (!first) out += '&';
    first = false;
    if (api::percent_decode(pair.substr(0, eq), true) == "token") {
      out.append(pair.substr(0, eq)).append("=REDACTED");
    } else {
      out.append(pair);
    }
    if (amp == std::string_view::npos) break;
    rest.remove_prefix(amp + 1);
  }
  return out;
}

std::vector<std::pair<std::string, std::string>> cors_headers(std::string_view origin,
                                                              const access_policy& policy) {
  if (origin.empty() || policy.allowed_origins.empty()) return {};
  const std::string o = lower(trimmed(origin));
  if (!listed(policy.allowed_origins, o)) return {};
  return {{"Access-Control-Allow-Origin", std::string(trimmed(origin))}, {"Vary", "Origin"}};
}

}  // namespace formation::server
