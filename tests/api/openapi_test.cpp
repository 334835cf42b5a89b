// The OpenAPI and AsyncAPI documents are kept true: every route the router
// serves is in one of them, and they list nothing the router does not serve.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "api/api_test_support.hpp"
#include "formation/api/problem.hpp"

namespace {

using namespace formation;
using formation::test::api_client;
using formation::test::body_of;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// Every route of the table is in exactly one of the two documents: a REST
// route in OpenAPI's paths with its method, a WebSocket upgrade in
// AsyncAPI's channels by its address; neither lists what is not served.
TEST(OpenApi, EveryRouteIsInExactlyOneOfTheTwoDocuments) {
  api_client c;
  const api::response r = c.get("/api/v1/openapi.json");
  ASSERT_EQ(r.status, 200);
  const nlohmann::json openapi = body_of(r);
  const nlohmann::json asyncapi = body_of(c.get("/api/v1/asyncapi.json"));
  EXPECT_EQ(openapi.at("openapi"), "3.1.0");
  EXPECT_EQ(asyncapi.at("asyncapi"), "3.0.0");
  std::set<std::string> addresses;
  for (const auto& [name, channel] : asyncapi.at("channels").items()) {
    addresses.insert(channel.at("address").get<std::string>());
  }
  std::set<std::pair<std::string, std::string>> served;
  std::set<std::string> upgrades;
  for (const api::route& route : c.service.routes().routes()) {
    if (!route.protocol.empty()) {
      upgrades.insert(route.pattern);
      EXPECT_TRUE(addresses.contains(route.pattern)) << "not in AsyncAPI: " << route.pattern;
      EXPECT_FALSE(openapi.at("paths").contains(route.pattern))
          << "an upgrade in OpenAPI: " << route.pattern;
      continue;
    }
    served.emplace(route.pattern, lower(route.method));
    EXPECT_FALSE(addresses.contains(route.pattern))
        << "a REST route in AsyncAPI: " << route.pattern;
    ASSERT_TRUE(openapi.at("paths").contains(route.pattern)) << route.pattern;
    EXPECT_TRUE(openapi["paths"][route.pattern].contains(lower(route.method)))
        << route.method << " " << route.pattern;
  }
  EXPECT_EQ(upgrades.size(), 3U);
  for (const std::string& address : addresses) {
    EXPECT_TRUE(upgrades.contains(address)) << "in AsyncAPI, not an upgrade: " << address;
  }
  const std::set<std::string> methods = {"get", "post", "put", "delete", "patch"};
  for (const auto& [path, item] : openapi.at("paths").items()) {
    for (const auto& [key, operation] : item.items()) {
      if (methods.contains(key)) {
        EXPECT_TRUE(served.contains({path, key}))
            << "documented, not served: " << key << " " << path;
      }
    }
  }
}

// Every $ref points at something the document defines.
TEST(OpenApi, ReferencesResolve) {
  api_client c;
  const nlohmann::json doc = body_of(c.get("/api/v1/openapi.json"));
  std::vector<std::string> refs;
  std::function<void(const nlohmann::json&)> walk = [&](const nlohmann::json& j) {
    if (j.is_object()) {
      for (const auto& [key, value] : j.items()) {
        if (key == "$ref") refs.push_back(value.get<std::string>());
        walk(value);
      }
    } else if (j.is_array()) {
      for (const auto& v : j) walk(v);
    }
  };
  walk(doc);
  ASSERT_FALSE(refs.empty());
  for (const std::string& ref : refs) {
    ASSERT_TRUE(ref.starts_with("#/")) << ref;
    EXPECT_TRUE(doc.contains(nlohmann::json::json_pointer(ref.substr(1)))) << ref;
  }
}

// The bearer scheme is declared for every operation but liveness.
TEST(OpenApi, DeclaresTheBearerTokenEverywhereButLiveness) {
  api_client c;
  const nlohmann::json doc = body_of(c.get("/api/v1/openapi.json"));
  EXPECT_EQ(doc.at("components").at("securitySchemes").at("bearer").at("scheme"), "bearer");
  EXPECT_EQ(doc.at("security"), nlohmann::json::parse(R"([{"bearer": []}])"));
  for (const auto& [path, operations] : doc.at("paths").items()) {
    for (const auto& [method, operation] : operations.items()) {
      const bool open = operation.contains("security") && operation.at("security").empty();
      EXPECT_EQ(open, path == "/healthz") << method << " " << path;
    }
  }
}

}  // namespace

namespace {

// The fixed 500 of a request no problem could answer is written by hand:
// it still has every member the document's Problem schema requires, of the
// schema's type.
TEST(OpenApi, TheUnansweredRequestsFixedProblemHasWhatTheSchemaRequires) {
  api_client c;
  const nlohmann::json schema =
      body_of(c.get("/api/v1/openapi.json")).at("components").at("schemas").at("Problem");
  const api::response r = api::unanswered_response();
  EXPECT_EQ(r.status, 500);
  EXPECT_EQ(r.content_type, "application/problem+json");
  const nlohmann::json problem = nlohmann::json::parse(r.body);
  ASSERT_FALSE(schema.at("required").empty());
  for (const auto& member : schema.at("required")) {
    const std::string name = member.get<std::string>();
    ASSERT_TRUE(problem.contains(name)) << name;
    const std::string type = schema.at("properties").at(name).at("type").get<std::string>();
    EXPECT_EQ(
        type == "integer" ? problem.at(name).is_number_integer() : problem.at(name).is_string(),
        true)
        << name << " should be " << type;
  }
  EXPECT_EQ(problem.at("status"), 500);
  EXPECT_FALSE(problem.at("detail").get<std::string>().empty());
}

}  // namespace
