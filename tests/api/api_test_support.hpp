#pragma once
// Calling the API without sockets: a service over an in-memory store.
#include <cstddef>
#include <memory>
#include <string>

#include "formation/api/json_codec.hpp"
#include "formation/api/service.hpp"
#include "formation/api/sqlite_store.hpp"

namespace formation::test {

using api_json = nlohmann::json;

struct api_client {
  api::sqlite_store db{":memory:"};
  api::service service{db};

  api::response call(const std::string& method, const std::string& target,
                     const std::string& body = "", const std::string& type = "application/json") {
    api::response r =
        service.handle({method, target, body.empty() && method != "POST" ? "" : type, body});
    r.body = api::whole_body(r);  // as the transport sends it
    return r;
  }
  api::response post(const std::string& target, const api_json& body) {
    return call("POST", target, body.dump());
  }
  api::response get(const std::string& target) { return call("GET", target); }
};

// A POST /simulations body: the paper's hexagon transform and formation, six
// agents in a row 1.5 apart centred on x = 0 at y = -4, avoidance radii 1 and 0.4.
inline api_json hexagon_run(double duration, double sample_interval = 0.1) {
  api_json z = api_json::array();
  for (int i = 0; i < 6; ++i) z.push_back({1.5 * i - 3.75, -4.0});
  return {{"transform", {{"kind", "paper_hexagon"}}},
          {"formation", {{"shape", {{"kind", "paper_hexagon"}, {"side", 2}}}}},
          {"avoidance", {{"detection_radius", 1}, {"avoidance_radius", 0.4}}},
          {"initial", {{"positions", z}}},
          {"duration", duration},
          {"sample_interval", sample_interval}};
}

// `depth` empty JSON arrays nested in one another.
inline std::string nested_arrays(std::size_t depth) {
  return std::string(depth, '[') + std::string(depth, ']');
}

inline api_json body_of(const api::response& r) { return api_json::parse(r.body); }

inline std::string header(const api::response& r, const std::string& name) {
  for (const auto& [key, value] : r.headers) {
    if (key == name) return value;
  }
  return "";
}

}  // namespace formation::test
