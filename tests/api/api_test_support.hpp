#pragma once
// Calling the API without sockets: a service over an in-memory store.
#include <memory>
#include <string>

#include "formation/api/json_codec.hpp"
#include "formation/api/service.hpp"

namespace formation::test {

using api_json = nlohmann::json;

struct api_client {
  api::store db{":memory:"};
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

inline api_json body_of(const api::response& r) { return api_json::parse(r.body); }

inline std::string header(const api::response& r, const std::string& name) {
  for (const auto& [key, value] : r.headers) {
    if (key == name) return value;
  }
  return "";
}

}  // namespace formation::test
