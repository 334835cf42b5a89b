// The OpenAPI document is kept true: every route the router serves is in it,
// with its method, and it lists nothing the router does not serve.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "api/api_test_support.hpp"

namespace {

using namespace formation;
using formation::test::api_client;
using formation::test::body_of;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

TEST(OpenApi, DocumentsExactlyTheRoutesServed) {
  api_client c;
  const api::response r = c.get("/api/v1/openapi.json");
  ASSERT_EQ(r.status, 200);
  const nlohmann::json doc = body_of(r);
  EXPECT_EQ(doc.at("openapi"), "3.1.0");
  std::set<std::pair<std::string, std::string>> served;
  for (const api::route& route : c.service.routes().routes()) {
    served.emplace(route.pattern, lower(route.method));
    ASSERT_TRUE(doc.at("paths").contains(route.pattern)) << route.pattern;
    EXPECT_TRUE(doc["paths"][route.pattern].contains(lower(route.method)))
        << route.method << " " << route.pattern;
  }
  const std::set<std::string> methods = {"get", "post", "put", "delete", "patch"};
  for (const auto& [path, item] : doc.at("paths").items()) {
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
