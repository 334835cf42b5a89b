#pragma once
// Request routing: a table of (method, path pattern) → handler, REST routes
// and WebSocket upgrades alike, and the one place where every failure
// becomes an RFC 9457 problem response.
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "formation/api/http_types.hpp"
#include "formation/api/stream_upgrade.hpp"

namespace formation::api {

using path_params = std::map<std::string, std::string>;
using handler = std::function<response(const request&, const path_params&)>;
// What a WebSocket upgrade of a route opens; throws an api_error to refuse it.
using upgrade_handler = std::function<stream::upgrade(const request&, const path_params&)>;

// How a transport may run a handler: `instant` ones answer from memory in
// microseconds (health, metrics, the OpenAPI document) and may run on a
// socket thread; `read` ones (a stored document, a file) take milliseconds;
// `compute` ones (analyses, stabilizers, simulations) may take seconds and
// are admitted to a bounded queue of their own, so reads never wait
// behind them.
enum class route_cost { compute, read, instant };

struct route {
  std::string method;
  std::string pattern;  // "/api/v1/transforms/{id}": a {name} segment matches one path segment
  route_cost cost = route_cost::compute;
  // The WebSocket protocol that takes an upgraded connection
  // (stream::json_protocol, stream::foxglove_protocol); empty for a REST route.
  std::string protocol;
};

class router {
 public:
  // Without a cost, a POST computes and any other method reads.
  void add(std::string method, std::string pattern, handler h,
           std::optional<route_cost> cost = std::nullopt);

  // A WebSocket endpoint: GET `pattern` with an Upgrade opens `protocol` as
  // `h` decides; without one, handle() answers 426 Upgrade Required.
  void add_upgrade(std::string pattern, std::string protocol, upgrade_handler h);

  // Never throws: 404 for an unknown path, 405 with Allow for a known path
  // and another method, 415 for a body that is not JSON, 400/422 from the
  // handlers' errors, 500 (without internals) for anything unexpected.
  [[nodiscard]] response handle(const request& r) const;

  // A WebSocket upgrade of r: what it opens, or the problem that refuses it
  // (the upgrade handler's, or handle()'s answer when r's route is not an
  // upgrade). Never throws.
  [[nodiscard]] std::variant<stream::upgrade, response> upgrade(const request& r) const;

  // The route that handles r; pattern "" when none (a bounded label for
  // metrics) and then cost instant (the error answer is immediate).
  [[nodiscard]] route route_of(const request& r) const;

  [[nodiscard]] std::vector<route> routes() const;

  // GET of a path outside /api/ that no route matches goes to h (the static
  // files); route_of names it static_route.
  void set_fallback(handler h);
  static constexpr const char* static_route = "/{static file}";

  // Called with the message of an unexpected exception (the 500's cause),
  // e.g. to log it; the client sees none of it.
  std::function<void(const std::string&)> on_internal_error;

 private:
  struct entry {
    route where;
    std::vector<std::string> segments;
    handler run;
    upgrade_handler open;  // set for a WebSocket upgrade
  };
  [[nodiscard]] bool falls_back(const request& r, const std::string& path) const;
  [[nodiscard]] response problem_of_current_exception() const;

  std::vector<entry> entries_;
  handler fallback_;
};

}  // namespace formation::api
