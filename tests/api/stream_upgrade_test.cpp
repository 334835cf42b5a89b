// The upgrades' queries, read once for every WebSocket endpoint: pacing as
// a start message's fields, nothing after a number, and /foxglove's choice
// of run; and the route table's upgrades on the service.
#include "formation/api/stream_upgrade.hpp"

#include <gtest/gtest.h>

#include "api/api_test_support.hpp"
#include "formation/api/problem.hpp"

namespace {

using namespace formation;
using formation::test::api_client;
using formation::test::body_of;

int status_of_query(const std::string& query) {
  try {
    (void)api::stream::pacing_of_query(query);
    (void)api::stream::desired_of_query(query);
    return 200;
  } catch (const api::api_error& e) {
    return e.status();
  }
}

TEST(StreamUpgrade, PacingDefaultsAsAStartMessage) {
  const auto pacing = api::stream::pacing_of_query("");
  EXPECT_EQ(pacing.speed, std::optional<double>(1.0));
  EXPECT_EQ(pacing.fps, std::optional<double>(30.0));
  EXPECT_FALSE(api::stream::desired_of_query(""));
}

TEST(StreamUpgrade, ReadsNumbersMaxAndDesired) {
  const auto pacing = api::stream::pacing_of_query("speed=2.5&fps=max");
  EXPECT_EQ(pacing.speed, std::optional<double>(2.5));
  EXPECT_FALSE(pacing.fps.has_value());
  EXPECT_FALSE(api::stream::pacing_of_query("speed=max").speed.has_value());
  EXPECT_EQ(api::stream::pacing_of_query("speed=1e-3").speed, std::optional<double>(1e-3));
  EXPECT_TRUE(api::stream::desired_of_query("desired=true"));
  EXPECT_FALSE(api::stream::desired_of_query("desired=false"));
}

TEST(StreamUpgrade, RefusesTrailingGarbageAndValuesOutOfBounds) {
  for (const char* query :
       {"speed=2x", "fps=30abc", "speed=2%20", "speed=%202", "speed=", "speed=nan", "speed=inf",
        "speed=0x10", "speed=1e-12", "speed=0", "speed=-1", "fps=0", "fps=1e9", "speed=fast",
        "desired=yes", "desired=1", "desired=", "speed=1&fps=30&desired=TRUE"}) {
    EXPECT_EQ(status_of_query(query), 400) << query;
  }
}

TEST(StreamUpgrade, TheRefusalNamesTheParameter) {
  try {
    (void)api::stream::pacing_of_query("fps=30abc");
    FAIL() << "fps=30abc was taken";
  } catch (const api::api_error& e) {
    EXPECT_NE(std::string(e.what()).find("fps"), std::string::npos) << e.what();
  }
}

TEST(StreamUpgrade, FoxgloveShowsExactlyOneRun) {
  const api::limits bounds;
  const auto replay = api::stream::foxglove_of_query("simulation=abc&speed=max", bounds);
  EXPECT_EQ(replay.simulation_id, std::optional<std::string>("abc"));
  EXPECT_FALSE(replay.simulation.has_value());
  EXPECT_FALSE(replay.pacing.speed.has_value());
  const auto live = api::stream::foxglove_of_query("start=%7B%22duration%22%3A1%7D", bounds);
  ASSERT_TRUE(live.simulation.has_value());
  EXPECT_EQ(live.simulation->at("duration"), 1);
  for (const char* query : {"", "speed=2", "simulation=", "simulation=a&start=%7B%7D",
                            "start=%5B%5D", "start=nope", "simulation=a&speed=2x"}) {
    EXPECT_THROW((void)api::stream::foxglove_of_query(query, bounds), api::api_error) << query;
  }
}

TEST(StreamUpgrade, AFoxgloveStartLongerThanABodyIs413) {
  api::limits bounds;
  bounds.max_body_bytes = 16;
  try {
    (void)api::stream::foxglove_of_query("start=%7B%22duration%22%3A1000000000000%7D", bounds);
    FAIL() << "a ?start= over the body limit was taken";
  } catch (const api::api_error& e) {
    EXPECT_EQ(e.status(), 413);
  }
}

// The service's table: the three upgrades, their protocols, and a replay's
// bad query answered by the table as a problem.
TEST(StreamUpgrade, TheServiceRoutesTheThreeUpgrades) {
  api_client c;
  const auto protocol_of = [&](const std::string& target) {
    return c.service.routes().route_of({"GET", target, "", ""}).protocol;
  };
  EXPECT_EQ(protocol_of("/api/v1/stream"), api::stream::json_protocol);
  EXPECT_EQ(protocol_of("/api/v1/simulations/abc/stream"), api::stream::json_protocol);
  EXPECT_EQ(protocol_of("/foxglove"), api::stream::foxglove_protocol);
  EXPECT_EQ(protocol_of("/api/v1/simulations/abc"), "");

  const auto bad =
      c.service.routes().upgrade({"GET", "/api/v1/simulations/abc/stream?speed=2x", "", ""});
  ASSERT_TRUE(std::holds_alternative<api::response>(bad));
  EXPECT_EQ(std::get<api::response>(bad).status, 400);
  const auto good = c.service.routes().upgrade(
      {"GET", "/api/v1/simulations/abc/stream?speed=2&desired=true", "", ""});
  ASSERT_TRUE(std::holds_alternative<api::stream::upgrade>(good));
  const auto& replay = std::get<api::stream::replay_upgrade>(std::get<api::stream::upgrade>(good));
  EXPECT_EQ(replay.simulation_id, "abc");
  EXPECT_EQ(replay.pacing.speed, std::optional<double>(2.0));
  EXPECT_TRUE(replay.desired);

  const api::response plain = c.get("/foxglove?simulation=abc");
  EXPECT_EQ(plain.status, 426);
  EXPECT_EQ(body_of(plain).at("type"), "urn:formation:problem:upgrade-required");
}

}  // namespace
