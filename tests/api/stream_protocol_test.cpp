// The streaming protocol's messages, without a socket.
#include "formation/api/stream_protocol.hpp"

#include <gtest/gtest.h>

#include "formation/api/limits.hpp"
#include "formation/api/problem.hpp"

namespace {

using namespace formation;
namespace st = formation::api::stream;
using nlohmann::json;

constexpr int depth = api::limits{}.max_json_depth;

std::string pointer_of(const std::string& message) {
  try {
    (void)st::parse(message, depth);
  } catch (const api::api_error& e) {
    return e.fields().empty() ? "(" + std::to_string(e.status()) + ")" : e.fields().front().pointer;
  }
  return "(accepted)";
}

TEST(StreamProtocol, ParsesEveryClientMessage) {
  const auto s = std::get<st::start>(
      st::parse(R"({"type":"start","simulation":{"duration":5},"fps":20,"speed":"max"})", depth));
  EXPECT_EQ(s.simulation.at("duration"), 5);
  EXPECT_EQ(s.fps, 20.0);
  EXPECT_FALSE(s.speed.has_value());
  const auto uncapped =
      std::get<st::start>(st::parse(R"({"type":"start","simulation":{},"fps":"max"})", depth));
  EXPECT_FALSE(uncapped.fps.has_value());
  const auto d = std::get<st::start>(st::parse(R"({"type":"start","simulation":{}})", depth));
  EXPECT_EQ(d.fps, 30.0);
  EXPECT_EQ(d.speed, 1.0);
  EXPECT_TRUE(std::holds_alternative<st::pause>(st::parse(R"({"type":"pause"})", depth)));
  EXPECT_TRUE(std::holds_alternative<st::resume>(st::parse(R"({"type":"resume"})", depth)));
  EXPECT_TRUE(std::holds_alternative<st::stop>(st::parse(R"({"type":"stop"})", depth)));
  EXPECT_EQ(std::get<st::set_speed>(st::parse(R"({"type":"speed","speed":2.5})", depth)).speed,
            2.5);
  EXPECT_EQ(std::get<st::retarget>(
                st::parse(R"({"type":"retarget","formation":{"points":[0,1]}})", depth))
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
  EXPECT_EQ(pointer_of(R"({"type":"start","simulation":{},"fps":true})"), "/fps");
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
    return std::get<st::start>(st::parse(text, depth));
  };
  EXPECT_FALSE(start_of(R"({"type":"start","simulation":{}})").desired);
  EXPECT_TRUE(start_of(R"({"type":"start","simulation":{},"desired":true})").desired);
  EXPECT_EQ(pointer_of(R"({"type":"start","simulation":{},"desired":"yes"})"), "/desired");
  EXPECT_FALSE(st::desired_of(json::object()));
  EXPECT_THROW((void)st::desired_of({{"desired", 1}}), api::api_error);
}

// speed in [0.001, 1000] or "max", fps in [1, 10000] or "max": at 1e-12 a
// replay would hand out everything at once, at fps 1e-9 a speed "max" run
// would wait for ever between frames.
TEST(StreamProtocol, PacingIsWithinItsBounds) {
  for (const char* speed : {"0.001", "1000", "\"max\"", "0.5"}) {
    SCOPED_TRACE(speed);
    EXPECT_EQ(pointer_of(std::string(R"({"type":"speed","speed":)") + speed + "}"), "(accepted)");
  }
  for (const char* speed : {"1e-12", "0.0009", "1000.5", "0", "\"fast\"", "true"}) {
    SCOPED_TRACE(speed);
    EXPECT_EQ(pointer_of(std::string(R"({"type":"speed","speed":)") + speed + "}"), "/speed");
    EXPECT_EQ(pointer_of(std::string(R"({"type":"start","simulation":{},"speed":)") + speed + "}"),
              "/speed");
  }
  EXPECT_EQ(pointer_of(R"({"type":"start","simulation":{},"fps":1})"), "(accepted)");
  EXPECT_EQ(pointer_of(R"({"type":"start","simulation":{},"fps":0.5})"), "/fps");
  EXPECT_EQ(pointer_of(R"({"type":"start","simulation":{},"fps":1e-9})"), "/fps");
  // the replay's and /foxglove's queries are read by the same functions
  EXPECT_THROW((void)st::speed_of({{"speed", 1e-12}}), api::api_error);
  EXPECT_THROW((void)st::fps_of({{"fps", 0.01}}), api::api_error);
  EXPECT_EQ(st::speed_of({{"speed", 0.001}}), 0.001);
  try {
    (void)st::speed_of({{"speed", 5000}});
    ADD_FAILURE() << "accepted";
  } catch (const api::api_error& e) {
    EXPECT_EQ(e.status(), 422);
    EXPECT_STREQ(e.what(), "speed is a number in [0.001, 1000] or \"max\"");
  }
}

// Every message carries only its own keys: the others are named.
TEST(StreamProtocol, UnknownKeysAreRefusedInEveryMessage) {
  EXPECT_EQ(pointer_of(R"({"type":"start","simulation":{},"rate":2})"), "/rate");
  EXPECT_EQ(pointer_of(R"({"type":"pause","speed":2})"), "/speed");
  EXPECT_EQ(pointer_of(R"({"type":"resume","at":1})"), "/at");
  EXPECT_EQ(pointer_of(R"({"type":"stop","now":true})"), "/now");
  EXPECT_EQ(pointer_of(R"({"type":"speed","speed":2,"fps":3})"), "/fps");
  EXPECT_EQ(pointer_of(R"({"type":"retarget","formation":{},"at":3})"), "/at");
  try {
    (void)st::parse(R"({"type":"stop","a":1,"b":2})", depth);
    ADD_FAILURE() << "accepted";
  } catch (const api::api_error& e) {
    EXPECT_EQ(e.status(), 422);
    EXPECT_EQ(e.slug(), "unknown-field");
    ASSERT_EQ(e.fields().size(), 2u);
    EXPECT_EQ(e.fields()[1].pointer, "/b");
  }
}

TEST(StreamProtocol, DeepMessagesAreRefusedWhileParsed) {
  const std::string deep = R"({"type":"start","simulation":{"x":)" + std::string(100'000, '[') +
                           std::string(100'000, ']') + "}}";
  try {
    (void)st::parse(deep, depth);
    ADD_FAILURE() << "accepted";
  } catch (const api::api_error& e) {
    EXPECT_EQ(e.status(), 400);
    EXPECT_STREQ(e.what(), "the message nests deeper than 64 levels");
  }
}

}  // namespace
