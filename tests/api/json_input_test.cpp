// Client JSON through the service: bodies nested too deep are 400s on every
// route that takes one, however deep the nesting goes; unknown keys are 422s
// listing each of them; integers, numbers, booleans and strings are what
// they say; matrices are shaped before they are allocated.
#include <gtest/gtest.h>

#include <chrono>

#include "api/api_test_support.hpp"
#include "formation/api/sqlite_store.hpp"

namespace {

using namespace formation;
using formation::test::api_client;
using formation::test::body_of;
using formation::test::nested_arrays;
using nlohmann::json;

const char* const routes_with_bodies[] = {"/api/v1/transforms",         "/api/v1/stabilizers",
                                          "/api/v1/stabilizers/verify", "/api/v1/formations",
                                          "/api/v1/simulations",        "/api/v1/potential"};

// A sum of sums `depth` deep around the constant 1.
std::string nested_sum(std::size_t depth) {
  std::string out;
  for (std::size_t i = 0; i < depth; ++i) out += R"({"kind":"sum","terms":[)";
  out += "1";
  for (std::size_t i = 0; i < depth; ++i) out += "]}";
  return out;
}

void expect_too_deep(const api::response& r, int limit) {
  EXPECT_EQ(r.status, 400) << r.body.substr(0, 200);
  EXPECT_EQ(r.content_type, "application/problem+json");
  const json problem = body_of(r);
  EXPECT_EQ(problem.at("type"), "urn:formation:problem:malformed-request");
  EXPECT_EQ(problem.at("detail"),
            "the request body nests deeper than " + std::to_string(limit) + " levels");
}

TEST(JsonDepth, HundredThousandNestedArraysInAnUnknownFieldAre400sOnEveryRoute) {
  api_client c;
  const std::string body = R"({"kind":"jacobi","n":3,"colour":)" + nested_arrays(100'000) + "}";
  for (const char* route : routes_with_bodies) {
    SCOPED_TRACE(route);
    const auto begin = std::chrono::steady_clock::now();
    expect_too_deep(c.call("POST", route, body), 64);
    EXPECT_LT(std::chrono::steady_clock::now() - begin, std::chrono::seconds(1));
  }
}

TEST(JsonDepth, ASumNestedFiftyThousandDeepIsA400) {
  api_client c;
  const std::string formation = R"({"points":[0,1,[0,1]],"scale":)" + nested_sum(50'000) + "}";
  const auto begin = std::chrono::steady_clock::now();
  expect_too_deep(c.call("POST", "/api/v1/formations", formation), 64);
  expect_too_deep(c.call("POST", "/api/v1/simulations",
                         R"({"transform":{"kind":"jacobi","n":3},"formation":)" + formation + "}"),
                  64);
  EXPECT_LT(std::chrono::steady_clock::now() - begin, std::chrono::seconds(1));
}

// Legitimate nesting fits the default: a sum of sums 30 deep (61 levels
// with the body and the terms arrays) is a formation like any other.
TEST(JsonDepth, TheDefaultTakesDeepButLegitimateTimeFunctions) {
  api_client c;
  const std::string formation = R"({"points":[0,1,[0,1]],"scale":)" + nested_sum(30) + "}";
  const api::response r = c.call("POST", "/api/v1/formations", formation);
  EXPECT_EQ(r.status, 201) << r.body;
}

// The limit is the service's (the --max-json-depth flag): exactly the limit
// passes, one level more is refused.
TEST(JsonDepth, TheLimitIsTheServicesOwn) {
  api::sqlite_store db(":memory:");
  api::limits bounds;
  bounds.max_json_depth = 4;
  api::service s(db, bounds);
  // depth 4: the body, scale (a sum), its terms, a constant among them
  const std::string four =
      R"({"points":[0,1],"scale":{"kind":"sum","terms":[1,{"kind":"constant","value":2}]}})";
  EXPECT_EQ(s.handle({"POST", "/api/v1/formations", "application/json", four}).status, 201);
  const std::string five =
      R"({"points":[0,1],"scale":{"kind":"sum","terms":[1,{"kind":"sum","terms":[2]}]}})";
  expect_too_deep(s.handle({"POST", "/api/v1/formations", "application/json", five}), 4);
}

// --- unknown fields ---

const json jacobi3 = {{"kind", "jacobi"}, {"n", 3}};

// The pointers of a 422 unknown-field answer, in the order given.
std::vector<std::string> unknown_pointers(const api::response& r) {
  EXPECT_EQ(r.status, 422) << r.body;
  const json problem = body_of(r);
  EXPECT_EQ(problem.value("type", ""), "urn:formation:problem:unknown-field") << r.body;
  std::vector<std::string> out;
  for (const json& e : problem.value("errors", json::array())) out.push_back(e.at("pointer"));
  return out;
}

using pointers = std::vector<std::string>;

TEST(UnknownFields, TransformsListEveryUnknownKeyOfTheirKind) {
  api_client c;
  EXPECT_EQ(unknown_pointers(c.post("/api/v1/transforms",
                                    {{"kind", "jacobi"}, {"n", 3}, {"size", 2}, {"colour", 1}})),
            (pointers{"/colour", "/size"}));
  // a key of another kind is unknown here
  EXPECT_EQ(
      unknown_pointers(c.post("/api/v1/transforms",
                              json::parse(R"({"kind":"matrix","matrix":[[1,0],[0,1]],"n":2})"))),
      (pointers{"/n"}));
  EXPECT_EQ(
      unknown_pointers(c.post("/api/v1/transforms", {{"kind", "paper_hexagon"}, {"order", 1}})),
      (pointers{"/order"}));
  // keys are RFC 6901 reference tokens
  EXPECT_EQ(
      unknown_pointers(c.post("/api/v1/transforms", {{"kind", "jacobi"}, {"n", 3}, {"a/b~c", 1}})),
      (pointers{"/a~1b~0c"}));
  // nothing was stored
  EXPECT_EQ(body_of(c.get("/api/v1/transforms")).at("items").size(), 0u);
}

TEST(UnknownFields, StabilizerVerifyAndPotentialBodies) {
  api_client c;
  json inline_unknown = {{"transform", {{"kind", "jacobi"}, {"n", 3}, {"extra", true}}}};
  EXPECT_EQ(unknown_pointers(c.post("/api/v1/stabilizers", inline_unknown)),
            (pointers{"/transform/extra"}));
  EXPECT_EQ(unknown_pointers(c.post("/api/v1/stabilizers", {{"transform", jacobi3}, {"speed", 1}})),
            (pointers{"/speed"}));
  EXPECT_EQ(unknown_pointers(c.post("/api/v1/stabilizers/verify",
                                    {{"transform", jacobi3}, {"d", {1, 1, 1}}, {"rate", 1}})),
            (pointers{"/rate"}));
  const json avoidance = {{"detection_radius", 2}, {"avoidance_radius", 1}};
  EXPECT_EQ(unknown_pointers(c.post("/api/v1/potential", {{"transform", jacobi3},
                                                          {"positions", {0, 5, 10}},
                                                          {"avoidance", avoidance},
                                                          {"dynamics", "single"}})),
            (pointers{"/dynamics"}));
  json bad_avoidance = avoidance;
  bad_avoidance["radius"] = 3;
  EXPECT_EQ(unknown_pointers(c.post(
                "/api/v1/potential",
                {{"transform", jacobi3}, {"positions", {0, 5, 10}}, {"avoidance", bad_avoidance}})),
            (pointers{"/avoidance/radius"}));
  EXPECT_EQ(body_of(c.get("/api/v1/transforms")).at("items").size(), 0u);
}

TEST(UnknownFields, FormationsShapesAndTimeFunctionsOfEveryKind) {
  api_client c;
  const auto refused = [&](const char* text) {
    return unknown_pointers(c.post("/api/v1/formations", json::parse(text)));
  };
  EXPECT_EQ(refused(R"({"shape":{"kind":"regular_polygon","n":4,"colour":"red"}})"),
            (pointers{"/shape/colour"}));
  EXPECT_EQ(refused(R"({"shape":{"kind":"paper_hexagon","n":6}})"), (pointers{"/shape/n"}));
  EXPECT_EQ(refused(R"({"points":[0,1],"name":"two"})"), (pointers{"/name"}));
  EXPECT_EQ(refused(R"({"points":[0,1],"scale":{"kind":"constant","value":1,"rate":0}})"),
            (pointers{"/scale/rate"}));
  EXPECT_EQ(refused(R"({"points":[0,1],"rotation":{"kind":"linear","rate":1,"value":2}})"),
            (pointers{"/rotation/value"}));
  EXPECT_EQ(refused(R"({"points":[0,1],"scale":{"kind":"sum","terms":[1,
                       {"kind":"sine","omega":1,"freq":2,"period":3}],"weight":1}})"),
            (pointers{"/scale/weight"}));
  EXPECT_EQ(refused(R"({"points":[0,1],"scale":{"kind":"sum","terms":[1,
                       {"kind":"sine","omega":1,"freq":2,"period":3}]}})"),
            (pointers{"/scale/terms/1/freq", "/scale/terms/1/period"}));
  EXPECT_EQ(refused(R"({"points":[0,1],"centroid":{"x":1,"z":2}})"), (pointers{"/centroid/z"}));
  EXPECT_EQ(refused(R"({"points":[0,1],"centroid":{"y":{"kind":"linear","slope":2}}})"),
            (pointers{"/centroid/y/slope"}));
}

TEST(UnknownFields, SimulationRequestsEverywhereInside) {
  api_client c;
  const json base = json::parse(R"({"transform":{"kind":"jacobi","n":3},
      "formation":{"shape":{"kind":"regular_polygon","n":3}},"duration":0.5})");
  const auto refused = [&](const char* patch) {
    json body = base;
    body.merge_patch(json::parse(patch));
    return unknown_pointers(c.post("/api/v1/simulations", body));
  };
  EXPECT_EQ(refused(R"({"steps":10,"name":"x"})"), (pointers{"/name", "/steps"}));
  EXPECT_EQ(refused(R"({"formation":{"shape":{"colour":"red"}}})"),
            (pointers{"/formation/shape/colour"}));
  EXPECT_EQ(refused(R"({"transform":{"masses":[1,1,1],"mass":1}})"), (pointers{"/transform/mass"}));
  EXPECT_EQ(refused(R"({"avoidance":{"detection_radius":2,"avoidance_radius":1,"k":1}})"),
            (pointers{"/avoidance/k"}));
  EXPECT_EQ(refused(R"({"initial":{"positions":[0,5,10],"accelerations":[0,0,0]}})"),
            (pointers{"/initial/accelerations"}));
  EXPECT_EQ(refused(R"({"initial":{"random":{"seed":3,"spread":2}}})"),
            (pointers{"/initial/random/spread"}));
  // an unknown field nested far below a known one: named, never stored
  json deep = json::array();
  for (int i = 0; i < 40; ++i) deep = json::array({deep});
  json body = base;
  body["formation"]["shape"]["colour"] = deep;
  EXPECT_EQ(unknown_pointers(c.post("/api/v1/simulations", body)),
            (pointers{"/formation/shape/colour"}));
  // and the same body without them runs
  const api::response ok = c.post("/api/v1/simulations", base);
  EXPECT_EQ(ok.status, 201) << ok.body;
}

TEST(UnknownFields, KnownButMisplacedInitialFieldsSayWhy) {
  api_client c;
  json body = json::parse(R"({"transform":{"kind":"jacobi","n":3},
      "formation":{"shape":{"kind":"regular_polygon","n":3}},"duration":0.5})");
  body["initial"] = {{"positions", {0, 5, 10}}, {"random", {{"seed", 1}}}};
  api::response r = c.post("/api/v1/simulations", body);
  EXPECT_EQ(r.status, 422);
  EXPECT_EQ(body_of(r).at("errors").at(0).at("pointer"), "/initial/random");
  body["initial"] = {{"velocities", {0, 0, 0}}};
  r = c.post("/api/v1/simulations", body);
  EXPECT_EQ(r.status, 422);
  EXPECT_EQ(body_of(r).at("errors").at(0).at("pointer"), "/initial/velocities");
}

// --- integers, numbers, booleans, strings ---

std::string refused_pointer(const api::response& r) {
  EXPECT_EQ(r.status, 422) << r.body;
  const json problem = body_of(r);
  EXPECT_EQ(problem.value("type", ""), "urn:formation:problem:invalid-field") << r.body;
  return problem.at("errors").at(0).at("pointer");
}

TEST(StrictTypes, IntegersMustBeIntegersWithinTheirRange) {
  api_client c;
  for (const char* n : {"6.7", "true", "3e9", "\"6\"", "-3000000000", "1e19"}) {
    SCOPED_TRACE(n);
    const api::response r =
        c.call("POST", "/api/v1/transforms", std::string(R"({"kind":"jacobi","n":)") + n + "}");
    EXPECT_EQ(refused_pointer(r), "/n");
  }
  // 6.0 is the integer 6, as JSON Schema's "integer" has it
  const api::response six = c.call("POST", "/api/v1/transforms", R"({"kind":"jacobi","n":6.0})");
  ASSERT_EQ(six.status, 201) << six.body;
  EXPECT_EQ(body_of(six).at("n"), 6);
  EXPECT_EQ(
      body_of(c.call("POST", "/api/v1/transforms", R"({"kind":"jacobi","n":3e9})")).at("detail"),
      "expected an integer in [-2147483648, 2147483647], got 3000000000.0");
  EXPECT_EQ(refused_pointer(c.call("POST", "/api/v1/transforms",
                                   R"({"kind":"jacobi","n":3,"order":[0,1.5,2]})")),
            "/order/1");
  EXPECT_EQ(refused_pointer(c.call("POST", "/api/v1/formations",
                                   R"({"shape":{"kind":"regular_polygon","n":true}})")),
            "/shape/n");
}

TEST(StrictTypes, SeedsAreUnsignedSixtyFourBitIntegers) {
  api_client c;
  const std::string head = R"({"transform":{"kind":"jacobi","n":3},
      "formation":{"shape":{"kind":"regular_polygon","n":3}},"duration":0.2,
      "initial":{"random":{"seed":)";
  for (const char* seed : {"-1", "1.5", "18446744073709551616", "false"}) {
    SCOPED_TRACE(seed);
    EXPECT_EQ(refused_pointer(c.call("POST", "/api/v1/simulations", head + seed + "}}}")),
              "/initial/random/seed");
  }
  const api::response largest =
      c.call("POST", "/api/v1/simulations", head + "18446744073709551615}}}");
  EXPECT_EQ(largest.status, 201) << largest.body;
}

TEST(StrictTypes, NumbersBooleansAndStringsAreNotConverted) {
  api_client c;
  EXPECT_EQ(refused_pointer(c.call("POST", "/api/v1/transforms",
                                   R"({"kind":"jacobi","n":3,"masses":[1,true,1]})")),
            "/masses/1");
  EXPECT_EQ(
      refused_pointer(c.call("POST", "/api/v1/transforms", R"({"kind":"jacobi","n":3,"name":5})")),
      "/name");
  EXPECT_EQ(refused_pointer(c.call("POST", "/api/v1/formations",
                                   R"({"shape":{"kind":"regular_polygon","n":4,"side":true}})")),
            "/shape/side");
  EXPECT_EQ(refused_pointer(c.call("POST", "/api/v1/formations",
                                   R"({"points":[0,1],"scale":{"kind":"linear","rate":"2"}})")),
            "/scale/rate");
  EXPECT_EQ(refused_pointer(c.call("POST", "/api/v1/stabilizers",
                                   R"({"transform":{"kind":"jacobi","n":3},"polish":1})")),
            "/polish");
  EXPECT_EQ(refused_pointer(c.call("POST", "/api/v1/stabilizers",
                                   R"({"transform":{"kind":"jacobi","n":3},"dynamics":1})")),
            "/dynamics");
  EXPECT_EQ(refused_pointer(c.call("POST", "/api/v1/simulations",
                                   R"({"transform":{"kind":"jacobi","n":3},
      "formation":{"shape":{"kind":"regular_polygon","n":3}},"duration":"10"})")),
            "/duration");
  // a number too large for a double is not valid JSON
  EXPECT_EQ(c.call("POST", "/api/v1/formations", R"({"points":[0,1],"scale":1e400})").status, 400);
}

// --- matrices ---

TEST(Matrices, TheShapeIsCheckedBeforeAnythingIsAllocated) {
  api_client c;
  // a 1000-wide first row, then 2,000,000 empty ones: a 422 at row 1
  std::string body = R"({"kind":"matrix","matrix":[[)";
  for (int i = 0; i < 1000; ++i) body += i ? ",1" : "1";
  body += "]";
  for (int i = 0; i < 2'000'000; ++i) body += ",[]";
  body += "]}";
  api::limits wide;
  // An agent limit above both dimensions: only the shape check stands
  // between this body and a 2,000,001 x 1000 resize (32 GB).
  wide.max_agents = 3'000'000;
  api::sqlite_store db(":memory:");
  api::service s(db, wide);
  const api::response r = s.handle({"POST", "/api/v1/transforms", "application/json", body});
  EXPECT_EQ(refused_pointer(r), "/matrix/1");
  // every row of the same nonzero length
  EXPECT_EQ(refused_pointer(
                c.call("POST", "/api/v1/transforms", R"({"kind":"matrix","matrix":[[],[]]})")),
            "/matrix/0");
  EXPECT_EQ(refused_pointer(c.call("POST", "/api/v1/transforms",
                                   R"({"kind":"matrix","matrix":[[1,0],[0,1],[1]]})")),
            "/matrix/2");
}

TEST(Matrices, RowsAndColumnsWithinTheAgentLimit) {
  api::sqlite_store db(":memory:");
  api::limits small;
  small.max_agents = 3;
  api::service s(db, small);
  const auto post = [&](const std::string& matrix) {
    return s.handle({"POST", "/api/v1/transforms", "application/json",
                     R"({"kind":"matrix","matrix":)" + matrix + "}"});
  };
  EXPECT_EQ(refused_pointer(post("[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]")), "/matrix");
  EXPECT_EQ(refused_pointer(post("[[1,0,0,0]]")), "/matrix");  // too wide, before the shape
  EXPECT_EQ(refused_pointer(post("[[1],[1],[1],[1]]")), "/matrix");
  EXPECT_EQ(post("[[1,0,0],[0,1,0],[1,1,1]]").status, 201);
}

}  // namespace
