// The streaming protocol's messages, without a socket.
#include "formation/api/stream_protocol.hpp"

#include <gtest/gtest.h>

#include "formation/api/problem.hpp"

namespace {

using namespace formation;
namespace st = formation::api::stream;
using nlohmann::json;

std::string pointer_of(const std::string& message) {
  try {
    (void)st::parse(message);
  } catch (const api::api_error& e) {
    return e.fields().empty() ? "(" + std::to_string(e.status()) + ")" : e.fields().front().pointer;
  }
  return "(accepted)";
}

TEST(StreamProtocol, ParsesEveryClientMessage) {
  const auto s = std::get<st::start>(
      st::parse(R"({"type":"start","simulation":{"duration":5},"fps":20,"speed":"max"})"));
  EXPECT_EQ(s.simulation.at("duration"), 5);
  EXPECT_EQ(s.fps, 20.0);
  EXPECT_FALSE(s.speed.has_value());
  const auto uncapped =
      std::get<st::start>(st::parse(R"({"type":"start","simulation":{},"fps":"max"})"));
  EXPECT_FALSE(uncapped.fps.has_value());
  const auto d = std::get<st::start>(st::parse(R"({"type":"start","simulation":{}})"));
  EXPECT_EQ(d.fps, 30.0);
  EXPECT_EQ(d.speed, 1.0);
  EXPECT_TRUE(std::holds_alternative<st::pause>(st::parse(R"({"type":"pause"})")));
  EXPECT_TRUE(std::holds_alternative<st::resume>(st::parse(R"({"type":"resume"})")));
  EXPECT_TRUE(std::holds_alternative<st::stop>(st::parse(R"({"type":"stop"})")));
  EXPECT_EQ(std::get<st::set_speed>(st::parse(R"({"type":"speed","speed":2.5})")).speed, 2.5);
  EXPECT_EQ(std::get<st::retarget>(st::parse(R"({"type":"retarget","formation":{"points":[0,1]}})"))
                .formation.at("points")
                .size(),
            2u);
}

TEST(StreamProtocol, BadMessagesNameTheField) {
  EXPECT_EQ(pointer_of("{not json"), "(400)");
  EXPECT_EQ(pointer_of(R"({"kind":"start"})"), "/type");
  EXPECT_EQ(pointer_of(R"({"type":"jump"})"), "/type");
  EXPECT_EQ(pointer_of(R"({"type":"start"})"), "/simulation");
  EXPECT_EQ(pointer_of(R"({"type":"start","simulation":{},"fps":0})"), "/fps");
  EXPECT_EQ(pointer_of(R"({"type":"start","simulation":{},"fps":10001})"), "/fps");
  EXPECT_EQ(pointer_of(R"({"type":"start","simulation":{},"fps":"fast"})"), "/fps");
  EXPECT_EQ(pointer_of(R"({"type":"start","simulation":{},"fps":10000})"), "(accepted)");
  EXPECT_EQ(pointer_of(R"({"type":"speed","speed":-1})"), "/speed");
  EXPECT_EQ(pointer_of(R"({"type":"speed"})"), "/speed");
  EXPECT_EQ(pointer_of(R"({"type":"retarget"})"), "/formation");
}

TEST(StreamProtocol, FramesCarryTheSampleAndTheDropCount) {
  core::simulation_sample s;
  s.t = 1.5;
  s.z = core::cvector::Constant(2, core::complex(1, -1));
  s.xi = core::cvector::Zero(2);
  s.error = 0.25;
  s.min_distance = 0.9;
  const json f = json::parse(st::frame(7, s, 2, nullptr, 3));
  EXPECT_EQ(f.at("type"), "frame");
  EXPECT_EQ(f.at("seq"), 7);
  EXPECT_EQ(f.at("segment"), 2);
  EXPECT_EQ(f.at("t"), 1.5);
  EXPECT_EQ(f.at("z").at(1), json::parse("[1.0,-1.0]"));
  EXPECT_EQ(f.at("dropped"), 3);
  EXPECT_FALSE(f.contains("velocity"));
  EXPECT_FALSE(f.contains("desired"));
  const json plain = json::parse(st::frame(8, s));
  EXPECT_FALSE(plain.contains("dropped"));
  EXPECT_EQ(plain.at("segment"), 0);
  const core::cvector goal = core::cvector::Constant(2, core::complex(0.5, 2));
  const json with_goal = json::parse(st::frame(9, s, 0, &goal));
  EXPECT_EQ(with_goal.at("desired"), json::parse("[[0.5,2.0],[0.5,2.0]]"));
}

TEST(StreamProtocol, DesiredIsAskedForWithABoolean) {
  const auto start_of = [](const std::string& text) {
    return std::get<st::start>(st::parse(text));
  };
  EXPECT_FALSE(start_of(R"({"type":"start","simulation":{}})").desired);
  EXPECT_TRUE(start_of(R"({"type":"start","simulation":{},"desired":true})").desired);
  EXPECT_EQ(pointer_of(R"({"type":"start","simulation":{},"desired":"yes"})"), "/desired");
  EXPECT_FALSE(st::desired_of(json::object()));
  EXPECT_THROW((void)st::desired_of({{"desired", 1}}), api::api_error);
}

}  // namespace
