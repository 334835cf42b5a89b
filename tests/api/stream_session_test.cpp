// The JSON streaming protocol's rules without a socket (docs/streaming.md):
// a live stream starts with its start message and nothing else, a started
// one answers bad messages and goes on, a replay takes no start and no
// retarget, and a retarget must keep the stream's n.
#include "formation/api/stream_session.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <future>

#include "api/api_test_support.hpp"

namespace {

using namespace formation;
using formation::test::api_client;
using formation::test::hexagon_run;
using nlohmann::json;
namespace st = api::stream;
using session = st::json_session;

std::string start_text(double duration) {
  return json{{"type", "start"}, {"simulation", hexagon_run(duration)}}.dump();
}

int answered_status(const session::decision& d) {
  const auto* a = std::get_if<session::answer>(&d);
  if (a == nullptr) return -1;
  EXPECT_EQ(a->message.at("type"), "error");
  return a->message.at("problem").at("status").get<int>();
}

int ended_status(const session::decision& d) {
  const auto* e = std::get_if<session::end>(&d);
  return e == nullptr ? -1 : e->problem.status();
}

std::shared_ptr<st::pacer> any_pacer() {
  return std::make_shared<st::pacer>(st::pacer::settings{});
}

TEST(StreamSession, ALiveStreamStartsWithItsStartMessageOnly) {
  api_client c;
  session s(c.service, std::nullopt);
  EXPECT_EQ(ended_status(s.on_text(R"({"type":"pause"})")), 400);
  EXPECT_EQ(ended_status(s.on_text("not json")), 400);
  EXPECT_EQ(ended_status(s.on_text(R"({"type":"start"})")), 422);  // no simulation
  const session::decision d = s.on_text(start_text(2));
  ASSERT_TRUE(std::holds_alternative<session::begin>(d));
  EXPECT_EQ(std::get<session::begin>(d).request.simulation.at("duration"), 2);
}

TEST(StreamSession, AStartedStreamAnswersBadMessagesAndAppliesControls) {
  api_client c;
  session s(c.service, std::nullopt);
  auto clock = any_pacer();
  s.producing(clock);
  EXPECT_EQ(answered_status(s.on_text(start_text(2))), 400);  // already started
  EXPECT_EQ(answered_status(s.on_text("{")), 400);
  EXPECT_EQ(answered_status(s.on_text(R"({"type":"jump"})")), 422);
  EXPECT_TRUE(std::holds_alternative<session::handled>(s.on_text(R"({"type":"pause"})")));
  EXPECT_TRUE(clock->paused());
  EXPECT_TRUE(std::holds_alternative<session::handled>(s.on_text(R"({"type":"resume"})")));
  EXPECT_FALSE(clock->paused());
  // a retarget before start_live has returned: the run is not there yet
  EXPECT_EQ(answered_status(s.on_text(
                R"({"type":"retarget","formation":{"shape":{"kind":"paper_hexagon","side":3}}})")),
            400);
}

TEST(StreamSession, AReplayTakesNoStartAndNoRetarget) {
  api_client c;
  session s(c.service, std::string("si_x"));
  EXPECT_TRUE(s.is_replay());
  s.producing(any_pacer());
  EXPECT_EQ(answered_status(s.on_text(start_text(2))), 400);
  EXPECT_EQ(answered_status(s.on_text(
                R"({"type":"retarget","formation":{"shape":{"kind":"paper_hexagon","side":3}}})")),
            400);
  EXPECT_TRUE(std::holds_alternative<session::handled>(s.on_text(R"({"type":"stop"})")));
}

// A live run, started as the transport starts it: a retarget to another n
// is a 422 naming /formation and the run goes on; one with the stream's n
// is applied (the stored run records a second segment).
TEST(StreamSession, ARetargetKeepsTheStreamsNumberOfAgents) {
  api_client c;
  session s(c.service, std::nullopt);
  const session::decision d = s.on_text(start_text(3));
  ASSERT_TRUE(std::holds_alternative<session::begin>(d));
  const st::start& request = std::get<session::begin>(d).request;
  auto clock = std::make_shared<st::pacer>(st::pacer::settings{1.0, 30.0, 4, 64});
  s.producing(clock);
  std::promise<st::ending> ended;
  std::promise<void> first_frame;
  std::atomic<bool> seen{false};
  st::live_stream live = st::start_live(
      c.service, request, clock,
      [&](const core::simulation_sample&, const core::desired_formation&, int) {
        if (!seen.exchange(true)) first_frame.set_value();
      },
      [&](st::ending e) { ended.set_value(std::move(e)); });
  const std::string id = live.simulation_id;
  s.started(live.run, live.agents);
  first_frame.get_future().wait();
  const session::decision wrong = s.on_text(
      R"({"type":"retarget","formation":{"shape":{"kind":"regular_polygon","n":5,"side":2}}})");
  ASSERT_EQ(answered_status(wrong), 422);
  EXPECT_EQ(std::get<session::answer>(wrong).message.at("problem").at("errors").at(0).at("pointer"),
            "/formation");
  EXPECT_TRUE(std::holds_alternative<session::handled>(
      s.on_text(R"({"type":"retarget","formation":{"shape":{"kind":"paper_hexagon","side":3}}})")));
  EXPECT_TRUE(
      std::holds_alternative<session::handled>(s.on_text(R"({"type":"speed","speed":"max"})")));
  const st::ending e = ended.get_future().get();
  EXPECT_EQ(e.message.at("type"), "summary");
  c.service.jobs().cancel_all_and_join();
  const json stored = formation::test::body_of(c.get("/api/v1/simulations/" + id));
  EXPECT_EQ(stored.at("segments").size(), 2U) << stored.dump().substr(0, 400);
}

}  // namespace
