// The router's error classes, all as RFC 9457 problem details made in one place.
#include "formation/api/router.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

#include "api/api_test_support.hpp"
#include "formation/api/problem.hpp"
#include "formation/core/error.hpp"

namespace {

using namespace formation;
using formation::test::body_of;
using formation::test::header;

api::router sample_router() {
  api::router r;
  r.add("GET", "/things/{id}", [](const api::request&, const api::path_params& p) {
    api::response out;
    out.body = nlohmann::json{{"id", p.at("id")}}.dump();
    return out;
  });
  r.add("DELETE", "/things/{id}",
        [](const api::request&, const api::path_params&) { return api::response{}; });
  r.add("POST", "/things", [](const api::request&, const api::path_params&) -> api::response {
    throw core::precondition_error("masses/2", "masses must be positive");
  });
  r.add("GET", "/boom", [](const api::request&, const api::path_params&) -> api::response {
    throw std::runtime_error("secret internal detail");
  });
  return r;
}

void expect_problem(const api::response& r, int status) {
  EXPECT_EQ(r.status, status);
  EXPECT_EQ(r.content_type, "application/problem+json");
  const nlohmann::json body = body_of(r);
  EXPECT_EQ(body.at("status"), status);
  EXPECT_TRUE(body.at("type").get<std::string>().starts_with("urn:formation:problem:"));
  EXPECT_FALSE(body.at("title").get<std::string>().empty());
  EXPECT_FALSE(body.at("detail").get<std::string>().empty());
}

TEST(Router, MatchesPathParameters) {
  const api::response r = sample_router().handle({"GET", "/things/abc?x=1", "", ""});
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(body_of(r).at("id"), "abc");
}

TEST(Router, UnknownPathIs404AndWrongMethodIs405WithAllow) {
  const api::router r = sample_router();
  expect_problem(r.handle({"GET", "/nothing", "", ""}), 404);
  expect_problem(r.handle({"GET", "/things/", "", ""}), 404);  // an empty id is no id
  const api::response wrong = r.handle({"PUT", "/things/abc", "application/json", "{}"});
  expect_problem(wrong, 405);
  EXPECT_EQ(header(wrong, "Allow"), "DELETE, GET");
}

TEST(Router, BodyMustBeJson) {
  expect_problem(sample_router().handle({"POST", "/things", "text/plain", "{}"}), 415);
}

TEST(Router, PreconditionErrorsBecome422WithAJsonPointer) {
  const api::response r =
      sample_router().handle({"POST", "/things", "application/json; charset=utf-8", "{}"});
  expect_problem(r, 422);
  EXPECT_EQ(body_of(r).at("errors").at(0).at("pointer"), "/masses/2");
}

TEST(Router, InternalErrorsAre500WithoutInternals) {
  api::router r = sample_router();
  std::string logged;
  r.on_internal_error = [&](const std::string& what) { logged = what; };
  const api::response out = r.handle({"GET", "/boom", "", ""});
  expect_problem(out, 500);
  EXPECT_EQ(out.body.find("secret"), std::string::npos);
  EXPECT_EQ(logged, "secret internal detail");
}

TEST(Router, RouteOfNamesThePatternAndItsCost) {
  api::router r = sample_router();
  r.add(
      "GET", "/fast", [](const api::request&, const api::path_params&) { return api::response{}; },
      api::route_cost::instant);
  EXPECT_EQ(r.route_of({"GET", "/things/7", "", ""}).pattern, "/things/{id}");
  EXPECT_EQ(r.route_of({"GET", "/things/7", "", ""}).cost, api::route_cost::read);
  EXPECT_EQ(r.route_of({"POST", "/things", "", ""}).cost, api::route_cost::compute);
  EXPECT_EQ(r.route_of({"GET", "/fast?x", "", ""}).cost, api::route_cost::instant);
  EXPECT_EQ(r.route_of({"GET", "/nothing", "", ""}).pattern, "");  // answered at once: a 404
  EXPECT_EQ(r.route_of({"PUT", "/things/7", "", ""}).cost, api::route_cost::instant);
}

TEST(Router, MediaTypesMatchCaseInsensitivelyWithParameters) {
  const api::router r = sample_router();
  // the handler's own 422 shows the body was let through as JSON
  for (const char* type :
       {"application/json", "APPLICATION/JSON", "Application/Json; charset=utf-8",
        "application/json ;charset=utf-8", " application/json"}) {
    expect_problem(r.handle({"POST", "/things", type, "{}"}), 422);
  }
  for (const char* type : {"", "text/plain", "application/jsonx", "application/json-seq",
                           "application/problem+json"}) {
    expect_problem(r.handle({"POST", "/things", type, "{}"}), 415);
  }
}

TEST(Router, ProblemsEchoingInvalidUtf8StayValidJson) {
  const api::router r = sample_router();
  const api::response out = r.handle({"GET", "/nothing\xff\xc0\xafhere", "", ""});
  expect_problem(out, 404);  // expect_problem parses the body as JSON
  EXPECT_NE(out.body.find("\xEF\xBF\xBD"), std::string::npos) << out.body;  // U+FFFD
  const api::response bad_type = r.handle({"POST", "/things", "text/\xfe", "{}"});
  expect_problem(bad_type, 415);
}

TEST(Router, AnythingThrownIsA500) {
  api::router r;
  r.add("GET", "/int",
        [](const api::request&, const api::path_params&) -> api::response { throw 42; });
  std::string logged;
  r.on_internal_error = [&](const std::string& what) { logged = what; };
  expect_problem(r.handle({"GET", "/int", "", ""}), 500);
  EXPECT_FALSE(logged.empty());
}

TEST(Router, QueryParametersArePercentDecoded) {
  EXPECT_EQ(api::query_parameter("a=1&name=x%20y+z&b", "name"), "x y z");
  EXPECT_EQ(api::query_parameter("a=1&b", "b"), "");
  EXPECT_FALSE(api::query_parameter("a=1", "c").has_value());
}

// An upgrade route: its protocol in route_of, the handler's plan from
// upgrade(), a 426 from handle() for a request without an Upgrade, and the
// handler's refusal as a problem.
api::router upgrade_router() {
  api::router r = sample_router();
  r.add_upgrade("/things/{id}/watch", "test.protocol",
                [](const api::request&, const api::path_params& p) -> api::stream::upgrade {
                  if (p.at("id") == "bad") throw api::bad_request("no such watch");
                  return api::stream::replay_upgrade{p.at("id"), {}, false};
                });
  return r;
}

TEST(Router, NamesTheProtocolOfAnUpgradeRoute) {
  const api::router r = upgrade_router();
  const api::route watch = r.route_of({"GET", "/things/7/watch", "", ""});
  EXPECT_EQ(watch.pattern, "/things/{id}/watch");
  EXPECT_EQ(watch.protocol, "test.protocol");
  EXPECT_EQ(watch.cost, api::route_cost::instant);
  EXPECT_TRUE(r.route_of({"GET", "/things/7", "", ""}).protocol.empty());
}

TEST(Router, AnUpgradeOpensWhatItsHandlerDecides) {
  const auto opened = upgrade_router().upgrade({"GET", "/things/7/watch?x=1", "", ""});
  ASSERT_TRUE(std::holds_alternative<api::stream::upgrade>(opened));
  const auto& plan = std::get<api::stream::upgrade>(opened);
  ASSERT_TRUE(std::holds_alternative<api::stream::replay_upgrade>(plan));
  EXPECT_EQ(std::get<api::stream::replay_upgrade>(plan).simulation_id, "7");
}

TEST(Router, AnUpgradeRefusedOrElsewhereIsAProblem) {
  const api::router r = upgrade_router();
  const auto refused = r.upgrade({"GET", "/things/bad/watch", "", ""});
  ASSERT_TRUE(std::holds_alternative<api::response>(refused));
  expect_problem(std::get<api::response>(refused), 400);
  const auto nowhere = r.upgrade({"GET", "/elsewhere", "", ""});
  ASSERT_TRUE(std::holds_alternative<api::response>(nowhere));
  expect_problem(std::get<api::response>(nowhere), 404);
  const auto rest = r.upgrade({"GET", "/things/7", "", ""});  // a REST route answers as itself
  ASSERT_TRUE(std::holds_alternative<api::response>(rest));
  EXPECT_EQ(std::get<api::response>(rest).status, 200);
}

TEST(Router, APlainRequestToAnUpgradeRouteIs426) {
  const api::router r = upgrade_router();
  const api::response plain = r.handle({"GET", "/things/7/watch", "", ""});
  expect_problem(plain, 426);
  EXPECT_EQ(header(plain, "Upgrade"), "websocket");
  EXPECT_EQ(header(plain, "Connection"), "Upgrade");
  const api::response post = r.handle({"POST", "/things/7/watch", "application/json", "{}"});
  expect_problem(post, 405);
  EXPECT_EQ(header(post, "Allow"), "GET");
}

}  // namespace
