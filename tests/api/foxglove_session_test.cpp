// The Foxglove protocol of one connection without a socket: serverInfo,
// subscribe and unsubscribe against the subscription table (each entry on
// its own, errors as status messages), and a sample as one Message Data per
// subscription.
#include "formation/api/foxglove_session.hpp"

#include <gtest/gtest.h>

namespace {

using namespace formation;
using nlohmann::json;
namespace fg = api::foxglove;

json status_of(const std::string& text) {
  const json m = json::parse(text);
  EXPECT_EQ(m.at("op"), "status");
  return m;
}

TEST(FoxgloveSession, ServerInfoSaysWhatTheConnectionShows) {
  api::stream::foxglove_upgrade replay;
  replay.simulation_id = "si_1";
  replay.pacing.speed = std::nullopt;
  const json info = fg::server_info(replay, "42");
  EXPECT_EQ(info.at("op"), "serverInfo");
  EXPECT_EQ(info.at("sessionId"), "42");
  EXPECT_EQ(info.at("metadata").at("source"), "replay");
  EXPECT_EQ(info.at("metadata").at("simulation_id"), "si_1");
  EXPECT_EQ(info.at("metadata").at("speed"), "max");
  EXPECT_EQ(info.at("metadata").at("fps"), json(30.0).dump());
  api::stream::foxglove_upgrade live;
  live.simulation = json::object();
  EXPECT_EQ(fg::server_info(live, "42").at("metadata").at("source"), "live");
}

TEST(FoxgloveSession, EachSubscriptionEntryStandsAlone) {
  fg::subscription_table table;
  const auto out = table.on_text(
      R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":1},{"id":2,"channelId":9},)"
      R"({"id":3,"channelId":3},{"id":1,"channelId":2},{"id":4,"channelId":1,"x":0}]})",
      64);
  EXPECT_TRUE(out.added);
  ASSERT_EQ(out.replies.size(), 3U);  // channel 9, id 1 in use, unknown key
  for (const std::string& r : out.replies) EXPECT_EQ(status_of(r).at("level"), 2) << r;
  EXPECT_NE(out.replies[0].find("/subscriptions/1/channelId"), std::string::npos) << out.replies[0];
  EXPECT_NE(out.replies[1].find("/subscriptions/3/id"), std::string::npos) << out.replies[1];
  const auto subs = table.snapshot();
  ASSERT_EQ(subs.size(), 2U);
  EXPECT_EQ(subs[0].id, 1U);
  EXPECT_EQ(subs[1].channel, 3);
}

TEST(FoxgloveSession, BadMessagesAreErrorStatusesAndChangeNothing) {
  fg::subscription_table table;
  for (const char* text : {"not json", R"({"op":"advertise"})", R"({"op":"subscribe"})",
                           R"({"op":"unsubscribe","subscriptionIds":3})", "[1]"}) {
    const auto out = table.on_text(text, 64);
    EXPECT_FALSE(out.added) << text;
    ASSERT_EQ(out.replies.size(), 1U) << text;
    const json status = status_of(out.replies[0]);
    EXPECT_EQ(status.at("level"), 2) << text;
    EXPECT_TRUE(status.at("id").get<std::string>().starts_with("urn:formation:problem:")) << text;
  }
  EXPECT_TRUE(table.snapshot().empty());
}

TEST(FoxgloveSession, UnsubscribingAnUnknownIdIsAWarning) {
  fg::subscription_table table;
  (void)table.on_text(R"({"op":"subscribe","subscriptions":[{"id":7,"channelId":2}]})", 64);
  const auto out = table.on_text(R"({"op":"unsubscribe","subscriptionIds":[7,8]})", 64);
  ASSERT_EQ(out.replies.size(), 1U);
  EXPECT_EQ(status_of(out.replies[0]).at("level"), 1);
  EXPECT_TRUE(table.snapshot().empty());
}

TEST(FoxgloveSession, ASampleIsOneMessageDataPerSubscription) {
  fg::subscription_table table;
  core::simulation_sample s;
  s.t = 0.5;
  s.z = core::cvector::Zero(3);
  s.xi = core::cvector::Zero(3);
  const core::desired_formation goal = core::desired_formation::regular_polygon(3, 1.0);
  EXPECT_TRUE(table.sample_messages(s, goal).empty());
  (void)table.on_text(
      R"({"op":"subscribe","subscriptions":[{"id":10,"channelId":1},{"id":11,"channelId":3}]})",
      64);
  const std::vector<std::string> messages = table.sample_messages(s, goal);
  ASSERT_EQ(messages.size(), 2U);
  EXPECT_EQ(messages[0], fg::message_data(10, fg::nanoseconds(0.5),
                                          fg::payload(1, s, goal, fg::nanoseconds(0.5))));
  EXPECT_EQ(messages[1], fg::message_data(11, fg::nanoseconds(0.5),
                                          fg::payload(3, s, goal, fg::nanoseconds(0.5))));
}

}  // namespace
