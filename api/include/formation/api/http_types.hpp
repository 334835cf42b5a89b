#pragma once
// The API's own request and response: what the router needs of HTTP and no
// more, so that it is a plain function testable without sockets. The Beast
// transport (server/) converts to and from these.
#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace formation::api {

struct request {
  std::string method;  // "GET", "POST", …
  std::string target;  // path and query, e.g. "/api/v1/transforms?limit=10"
  std::string content_type;
  std::string body;
  std::string if_none_match = {};  // the If-None-Match header (static files' revalidation)
  // Set by the transport when the client disconnects (null: never). Handlers
  // doing long work stop when it becomes true (compute_budget.hpp).
  std::shared_ptr<const std::atomic<bool>> abandoned = {};
};

struct response {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;  // e.g. Location, Allow
  // A body too big to hold at once (a stored trajectory): the transport
  // sends what each call returns, in order, until nullopt (chunked transfer
  // coding), and `body` is unused. Calls may block on the store.
  std::function<std::optional<std::string>()> body_pieces = {};
};

// The whole body: `body`, or all of body_pieces (which it consumes).
[[nodiscard]] std::string whole_body(response& r);

// "/a/b?x=1&y=2" → path "/a/b" and the raw query "x=1&y=2".
struct split_target {
  std::string path;
  std::string query;
};
[[nodiscard]] split_target split(const std::string& target);

// "%2e%2E" → "..". A '+' is a space in a query (form encoding), not in a
// path. A '%' not followed by two hex digits stays as it is.
[[nodiscard]] std::string percent_decode(std::string_view s, bool plus_is_space);

// The value of key in a query string ("a=1&b=2"), percent-decoded.
[[nodiscard]] std::optional<std::string> query_parameter(const std::string& query,
                                                         const std::string& key);

}  // namespace formation::api
