#include "formation/api/router.hpp"

#include <algorithm>
#include <cctype>
#include <exception>
#include <string_view>
#include <utility>

#include "formation/api/problem.hpp"

namespace formation::api {
namespace {

std::vector<std::string> segments_of(const std::string& path) {
  std::vector<std::string> out;
  std::size_t start = 1;  // paths begin with '/'
  while (start <= path.size()) {
    const std::size_t slash = path.find('/', start);
    const std::size_t end = slash == std::string::npos ? path.size() : slash;
    out.push_back(path.substr(start, end - start));
    if (slash == std::string::npos) break;
    start = slash + 1;
  }
  return out;
}

bool matches(const std::vector<std::string>& pattern, const std::vector<std::string>& path,
             path_params& params) {
  if (pattern.size() != path.size()) return false;
  path_params found;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    const std::string& p = pattern[i];
    if (p.size() > 2 && p.front() == '{' && p.back() == '}') {
      if (path[i].empty()) return false;
      found[p.substr(1, p.size() - 2)] = path[i];
    } else if (p != path[i]) {
      return false;
    }
  }
  params = std::move(found);
  return true;
}

bool carries_body(const std::string& method) { return method == "POST" || method == "PUT"; }

// "application/json", in any case, with optional white space and parameters
// (RFC 9110 §8.3.1: the type and subtype are case-insensitive).
bool is_json(const std::string& content_type) {
  std::string_view media = content_type;
  media = media.substr(0, media.find(';'));
  const auto blank = [](char c) { return c == ' ' || c == '\t'; };
  while (!media.empty() && blank(media.front())) media.remove_prefix(1);
  while (!media.empty() && blank(media.back())) media.remove_suffix(1);
  constexpr std::string_view json_type = "application/json";
  return media.size() == json_type.size() &&
         std::equal(media.begin(), media.end(), json_type.begin(), [](char a, char b) {
           return std::tolower(static_cast<unsigned char>(a)) == b;
         });
}

}  // namespace

void router::add(std::string method, std::string pattern, handler h,
                 std::optional<route_cost> cost) {
  std::vector<std::string> segments = segments_of(pattern);
  const route_cost c = cost.value_or(method == "POST" ? route_cost::compute : route_cost::read);
  entries_.push_back(
      {{std::move(method), std::move(pattern), c, ""}, std::move(segments), std::move(h), {}});
}

void router::add_upgrade(std::string pattern, std::string protocol, upgrade_handler h) {
  std::vector<std::string> segments = segments_of(pattern);
  handler plain = [](const request& r, const path_params&) -> response {
    api_error refusal(
        426, "upgrade-required", "Upgrade Required",
        split(r.target).path + " is a WebSocket endpoint: send an Upgrade: websocket request");
    refusal.headers = {{"Upgrade", "websocket"}, {"Connection", "Upgrade"}};
    throw refusal;
  };
  // Reading the query is all an upgrade decides before the socket is handed over.
  entries_.push_back({{"GET", std::move(pattern), route_cost::instant, std::move(protocol)},
                      std::move(segments),
                      std::move(plain),
                      std::move(h)});
}

std::variant<stream::upgrade, response> router::upgrade(const request& r) const {
  try {
    const std::vector<std::string> path = segments_of(split(r.target).path);
    for (const entry& e : entries_) {
      path_params params;
      if (!e.open || e.where.method != r.method || !matches(e.segments, path, params)) continue;
      return e.open(r, params);
    }
  } catch (...) {
    return problem_of_current_exception();
  }
  return handle(r);
}

std::vector<route> router::routes() const {
  std::vector<route> out;
  for (const entry& e : entries_) out.push_back(e.where);
  return out;
}

void router::set_fallback(handler h) { fallback_ = std::move(h); }

bool router::falls_back(const request& r, const std::string& path) const {
  return fallback_ && r.method == "GET" && path.rfind("/api/", 0) != 0;
}

route router::route_of(const request& r) const {
  const std::string target_path = split(r.target).path;
  const std::vector<std::string> path = segments_of(target_path);
  path_params ignored;
  bool path_known = false;
  for (const entry& e : entries_) {
    if (!matches(e.segments, path, ignored)) continue;
    if (e.where.method == r.method) return e.where;
    path_known = true;
  }
  if (!path_known && falls_back(r, target_path)) {
    return {r.method, static_route, route_cost::read, ""};  // reads a file
  }
  return {r.method, "", route_cost::instant, ""};
}

response router::handle(const request& r) const {
  try {
    const std::string target_path = split(r.target).path;
    const std::vector<std::string> path = segments_of(target_path);
    std::vector<std::string> allowed;
    for (const entry& e : entries_) {
      path_params params;
      if (!matches(e.segments, path, params)) continue;
      if (e.where.method != r.method) {
        allowed.push_back(e.where.method);
        continue;
      }
      if (carries_body(r.method) && !is_json(r.content_type)) {
        throw api_error(
            415, "unsupported-media-type", "Unsupported Media Type",
            "the request body must be application/json, got \"" + r.content_type + "\"");
      }
      return e.run(r, params);
    }
    if (allowed.empty() && falls_back(r, target_path)) return fallback_(r, {});
    if (allowed.empty()) {
      throw not_found("no route for " + r.method + " " + target_path);
    }
    std::sort(allowed.begin(), allowed.end());
    allowed.erase(std::unique(allowed.begin(), allowed.end()), allowed.end());
    std::string allow;
    for (const std::string& m : allowed) allow += (allow.empty() ? "" : ", ") + m;
    api_error error(405, "method-not-allowed", "Method Not Allowed",
                    r.method + " is not allowed here; allowed: " + allow);
    error.headers.emplace_back("Allow", allow);
    throw error;
  } catch (...) {
    return problem_of_current_exception();
  }
}

// The answer to whatever a handler threw; a 500 is reported to
// on_internal_error with its cause, which the client does not see.
response router::problem_of_current_exception() const {
  api_error problem = current_problem();
  if (problem.status() == 500 && on_internal_error) {
    try {
      throw;
    } catch (const std::exception& e) {
      on_internal_error(e.what());
    } catch (...) {
      on_internal_error("an exception that is not a std::exception");
    }
  }
  return problem_response(problem);
}

}  // namespace formation::api
