// The Foxglove WebSocket protocol's bytes (foxglove.websocket.v1 spec):
// Message Data layout, the nanosecond clock, the advertised channels and
// their payloads, and the status messages.
#include "formation/api/foxglove_protocol.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace {

using namespace formation;
using nlohmann::json;
namespace fox = api::foxglove;

TEST(FoxgloveProtocol, MessageDataIsOpcodeLittleEndianIdAndTimestampThenPayload) {
  const std::string m = fox::message_data(0x01020304u, 0x1122334455667788ull, "{}");
  const std::string expected =
      std::string("\x01", 1) + "\x04\x03\x02\x01" + "\x88\x77\x66\x55\x44\x33\x22\x11" + "{}";
  EXPECT_EQ(m, expected);
}

TEST(FoxgloveProtocol, SimulatedSecondsOnTheNanosecondClock) {
  EXPECT_EQ(fox::nanoseconds(0.0), 0u);
  EXPECT_EQ(fox::nanoseconds(1.5), 1'500'000'000u);
  EXPECT_EQ(fox::nanoseconds(0.1), 100'000'000u);  // rounded, not truncated
  EXPECT_EQ(fox::nanoseconds(-2.0), 0u);
}

TEST(FoxgloveProtocol, FourJsonChannelsEachWithAJsonSchema) {
  const json a = fox::advertisement();
  EXPECT_EQ(a.at("op"), "advertise");
  ASSERT_EQ(a.at("channels").size(), 4u);
  std::vector<std::string> topics;
  for (const json& c : a.at("channels")) {
    topics.push_back(c.at("topic"));
    EXPECT_EQ(c.at("encoding"), "json");
    EXPECT_EQ(c.at("schemaEncoding"), "jsonschema");
    const json schema = json::parse(c.at("schema").get<std::string>());  // a string, parseable
    EXPECT_EQ(schema.at("title"), c.at("schemaName"));
    EXPECT_EQ(schema.at("type"), "object");
  }
  EXPECT_EQ(topics, (std::vector<std::string>{"/formation/agents", "/formation/desired",
                                              "/formation/metrics", "/formation/poses"}));
  EXPECT_EQ(a.at("channels")[3].at("schemaName"), "foxglove.PosesInFrame");
}

TEST(FoxgloveProtocol, PayloadsOfASample) {
  core::simulation_sample s;
  s.t = 2.25;
  s.z = core::cvector(3);
  s.z << core::complex{1, 2}, core::complex{-1, 0}, core::complex{0, -3};
  s.error = 0.5;
  s.min_distance = std::numeric_limits<double>::infinity();
  const core::desired_formation goal = core::desired_formation::regular_polygon(3, 1.0);
  const std::uint64_t ns = fox::nanoseconds(s.t);

  const json agents = json::parse(fox::payload(fox::agents, s, goal, ns));
  EXPECT_EQ(agents.at("timestamp"), (json{{"sec", 2}, {"nsec", 250'000'000}}));
  EXPECT_EQ(agents.at("positions")[0], (json{{"x", 1.0}, {"y", 2.0}}));
  EXPECT_EQ(agents.at("positions").size(), 3u);
  EXPECT_FALSE(agents.contains("velocities"));

  const json desired = json::parse(fox::payload(fox::desired, s, goal, ns));
  const core::cvector zd = goal.desired(s.t).position;
  EXPECT_DOUBLE_EQ(desired.at("positions")[1].at("x").get<double>(), zd(1).real());
  EXPECT_DOUBLE_EQ(desired.at("positions")[1].at("y").get<double>(), zd(1).imag());

  const json metrics = json::parse(fox::payload(fox::metrics, s, goal, ns));
  EXPECT_EQ(metrics, (json{{"t", 2.25}, {"error", 0.5}, {"min_distance", nullptr}}));

  const json poses = json::parse(fox::payload(fox::poses, s, goal, ns));
  EXPECT_EQ(poses.at("frame_id"), "world");
  EXPECT_EQ(poses.at("poses")[2].at("position"), (json{{"x", 0.0}, {"y", -3.0}, {"z", 0.0}}));
  EXPECT_EQ(poses.at("poses")[2].at("orientation").at("w"), 1.0);
}

TEST(FoxgloveProtocol, StatusMessages) {
  EXPECT_EQ(json::parse(fox::status_json(1, "careful", "x")),
            (json{{"op", "status"}, {"level", 1}, {"message", "careful"}, {"id", "x"}}));
  const json problem = {{"title", "Invalid field"},
                        {"detail", "no such channel"},
                        {"errors", {{{"pointer", "/subscriptions/0/channelId"}}}}};
  EXPECT_EQ(fox::problem_message(problem),
            "Invalid field: no such channel (/subscriptions/0/channelId)");
  const json end = json::parse(
      fox::ending_status({{"type", "summary"},
                          {"simulation_id", "si_1"},
                          {"summary", {{"stop", "completed"}, {"final_error", 0.25}}}}));
  EXPECT_EQ(end.at("level"), 0);
  EXPECT_EQ(end.at("id"), "summary");
  EXPECT_EQ(end.at("message"), "simulation si_1 ended: stop completed, final error 0.25");
  EXPECT_EQ(json::parse(fox::ending_status({{"type", "error"}, {"problem", problem}})).at("level"),
            2);
}

}  // namespace
