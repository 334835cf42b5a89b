// What a stream streams, without the socket: a live run is the same
// simulation a POST runs, a retarget switches the formation and continues
// from the state reached, and a replay gives back the stored samples.
#include "formation/api/stream_run.hpp"

#include <gtest/gtest.h>

#include <future>
#include <stdexcept>
#include <tuple>
#include <vector>

#include "api/api_test_support.hpp"
#include "formation/api/formation_json.hpp"
#include "formation/api/problem.hpp"
#include "formation/api/stream_service.hpp"
#include "support/matrix_near.hpp"

namespace {

using namespace formation;
using formation::test::api_client;
using formation::test::body_of;
using formation::test::hexagon_run;
using nlohmann::json;
namespace st = api::stream;

st::pacer::settings as_fast_as_possible() { return {std::nullopt, std::nullopt, 4, 64}; }

struct recorded {
  std::vector<core::simulation_sample> samples;
  std::vector<int> goal_sizes;
};

TEST(StreamRun, ALiveRunStreamsTheSamplesOfThePlainSimulation) {
  api_client c;
  const api::simulation_setup setup =
      api::simulation_from_request(hexagon_run(5), c.db, c.service.bounds());
  const core::simulation_result plain =
      core::simulate(setup.dynamics, setup.initial, setup.options);
  st::pacer clock(as_fast_as_possible());
  st::live_run run(setup, clock);
  recorded got;
  const st::live_run::outcome o = run.run(
      [&](const core::simulation_sample& s, const core::desired_formation& goal, int segment) {
        EXPECT_EQ(segment, 0);
        got.samples.push_back(s);
        got.goal_sizes.push_back(goal.size());
      },
      [](double) { return true; });
  ASSERT_EQ(got.samples.size(), plain.samples.size());  // no fps cap: every sample
  for (std::size_t k = 0; k < plain.samples.size(); ++k) {
    EXPECT_EQ(got.samples[k].t, plain.samples[k].t);
    EXPECT_EQ(got.samples[k].z, plain.samples[k].z) << "at t = " << plain.samples[k].t;
  }
  EXPECT_EQ(o.result.samples.size(), plain.samples.size());
  EXPECT_EQ(o.result.summary.final_error, plain.summary.final_error);
  EXPECT_EQ(o.segments.size(), 1u);
}

TEST(StreamRun, RetargetContinuesFromTheStateReachedTowardsTheNewFormation) {
  api_client c;
  const api::simulation_setup setup =
      api::simulation_from_request(hexagon_run(30), c.db, c.service.bounds());
  st::pacer clock(as_fast_as_possible());
  st::live_run run(setup, clock);
  const json square_spec = {{"shape", {{"kind", "regular_polygon"}, {"n", 6}, {"side", 3}}}};
  recorded got;
  std::vector<int> segments;
  bool retargeted = false;
  const st::live_run::outcome o = run.run(
      [&](const core::simulation_sample& s, const core::desired_formation&, int segment) {
        got.samples.push_back(s);
        segments.push_back(segment);
        if (!retargeted && s.t >= 15.0 - 1e-9) {  // from the producer's own thread
          retargeted = true;
          run.retarget(api::formation_from_spec(square_spec, c.service.bounds()), square_spec);
        }
      },
      [](double) { return true; });
  ASSERT_EQ(o.segments.size(), 2u);
  const double switched = o.segments[1].at("start_time").get<double>();
  EXPECT_NEAR(switched, 15.1, 1e-9);  // the segment ends at the next sample
  EXPECT_EQ(o.segments[1].at("formation"), square_spec);
  // simulated time strictly increases across the switch, to the end
  for (std::size_t k = 1; k < got.samples.size(); ++k) {
    ASSERT_LT(got.samples[k - 1].t, got.samples[k].t);
  }
  EXPECT_NEAR(got.samples.back().t, 30.0, 1e-9);
  // Stored and streamed: one sample per 0.1 s. At the switch the stream
  // shows the new segment's first sample (the error against the new shape),
  // the store keeps the old segment's last (the same state).
  ASSERT_EQ(o.result.samples.size(), got.samples.size());
  ASSERT_EQ(o.result.samples.size(), 301u);
  const std::size_t k_switch = 151;
  EXPECT_NEAR(o.result.samples[k_switch].t, switched, 1e-12);
  EXPECT_EQ(o.result.samples[k_switch].z, got.samples[k_switch].z);
  EXPECT_LT(o.result.samples[k_switch].error, 1e-3);
  EXPECT_GT(got.samples[k_switch].error, 1.0);
  // the frames say which formation they track from the switch on
  for (std::size_t k = 0; k < segments.size(); ++k) {
    ASSERT_EQ(segments[k], k < k_switch ? 0 : 1) << "sample " << k;
  }
  // before: on the hexagon; just after: far from the new shape; at the end: on it
  const auto at = [&](double t) {
    for (const auto& s : got.samples) {
      if (s.t >= t - 1e-9) return s;
    }
    return got.samples.back();
  };
  EXPECT_LT(at(15.0).error, 1e-3);
  EXPECT_GT(at(switched).error, 1.0);
  EXPECT_LT(got.samples.back().error, 1e-3);
  // and it agrees with a fresh run of the new formation from that state
  const core::simulation_sample& from = at(switched);
  core::simulation_options options = setup.options;
  options.start_time = from.t;
  options.duration = 30.0 - from.t;
  const core::formation_dynamics square(setup.dynamics.phi(), setup.dynamics.d(),
                                        api::formation_from_spec(square_spec, c.service.bounds()),
                                        setup.dynamics.radii(), setup.dynamics.d2(),
                                        setup.dynamics.pairing());
  const core::simulation_result fresh = core::simulate(square, {from.z, std::nullopt}, options);
  EXPECT_MATRIX_NEAR(got.samples.back().z, fresh.samples.back().z, 1e-12);
}

TEST(StreamRun, AReplayStreamsTheStoredSamples) {
  api_client c;
  const json posted = body_of(c.post("/api/v1/simulations", hexagon_run(3)));
  const json trajectory =
      body_of(c.get("/api/v1/simulations/" + posted.at("id").get<std::string>() + "/trajectory"));
  const std::optional<st::stored_run> stored =
      st::load_stored_run(c.db, posted.at("id").get<std::string>());
  ASSERT_TRUE(stored.has_value());
  st::pacer clock(as_fast_as_possible());
  recorded got;
  EXPECT_TRUE(st::replay(
      *stored, c.service.bounds(), clock,
      [&](const core::simulation_sample& s, const core::desired_formation& g, int segment) {
        EXPECT_EQ(segment, 0);
        got.samples.push_back(s);
        got.goal_sizes.push_back(g.size());
      }));
  ASSERT_EQ(got.samples.size(), trajectory.at("t").size());
  for (std::size_t k = 0; k < got.samples.size(); ++k) {
    EXPECT_EQ(got.samples[k].t, trajectory.at("t")[k].get<double>());
    EXPECT_EQ(got.samples[k].error, trajectory.at("error")[k].get<double>());
    EXPECT_EQ(got.samples[k].z, trajectory.at("z")[k].get<core::cvector>());
    EXPECT_EQ(got.goal_sizes[k], 6);
  }
  EXPECT_FALSE(st::load_stored_run(c.db, "si_nope").has_value());
}

// What a replay tracks at time t: the request's formation, then each
// retarget's from its start time on; the sample at a switch time is the
// ended segment's (the store keeps that one).
TEST(StreamRun, ScheduleFollowsTheStoredSegments) {
  const api::limits bounds;
  const json hexagon = {{"shape", {{"kind", "paper_hexagon"}, {"side", 2}}}};
  const json square = {{"shape", {{"kind", "regular_polygon"}, {"n", 6}, {"side", 3}}}};
  const json document = {{"request", {{"formation", hexagon}}},
                         {"segments",
                          {{{"start_time", 0.0}, {"formation", hexagon}},
                           {{"start_time", 15.1}, {"formation", square}},
                           {{"start_time", 20.0}, {"formation", nullptr}}}}};
  const st::formation_schedule schedule(document, bounds);
  EXPECT_EQ(schedule.segment_at(0.0), 0);
  EXPECT_EQ(schedule.segment_at(15.1), 0);
  EXPECT_EQ(schedule.segment_at(15.2), 1);
  EXPECT_EQ(schedule.segment_at(20.5), 2);
  const core::desired_formation h = api::formation_from_spec(hexagon, bounds);
  const core::desired_formation q = api::formation_from_spec(square, bounds);
  EXPECT_EQ(schedule.at(15.1).desired(15.1).position, h.desired(15.1).position);
  EXPECT_EQ(schedule.at(15.2).desired(15.2).position, q.desired(15.2).position);
  // a segment without a formation of its own keeps the one before
  EXPECT_EQ(schedule.at(20.5).desired(20.5).position, q.desired(20.5).position);
  // a stored run that was never retargeted
  const st::formation_schedule plain({{"request", {{"formation", hexagon}}}}, bounds);
  EXPECT_EQ(plain.segment_at(99.0), 0);
  EXPECT_EQ(plain.at(99.0).desired(99.0).position, h.desired(99.0).position);
}

TEST(StreamRun, AStoppedReplayReportsIt) {
  api_client c;
  const json posted = body_of(c.post("/api/v1/simulations", hexagon_run(3)));
  const auto stored = st::load_stored_run(c.db, posted.at("id").get<std::string>());
  st::pacer clock(as_fast_as_possible());
  int frames = 0;
  EXPECT_FALSE(st::replay(*stored, c.service.bounds(), clock,
                          [&](const core::simulation_sample&, const core::desired_formation&, int) {
                            if (++frames == 5) clock.stop();
                          }));
  EXPECT_EQ(frames, 5);
}

// A run that fails inside the server ends its stream with a 500 problem,
// marked internal (the transport closes with 1011), and is stored as failed.
TEST(StreamService, AFailureInsideTheRunEndsTheStreamAsInternal) {
  api_client c;
  st::start message{hexagon_run(3), std::nullopt, std::nullopt};
  auto clock = std::make_shared<st::pacer>(as_fast_as_possible());
  std::promise<st::ending> ended;
  const st::live_stream live = st::start_live(
      c.service, message, clock,
      [](const core::simulation_sample& s, const core::desired_formation&, int) {
        if (s.t > 1.0) throw std::runtime_error("the frame could not be made");
      },
      [&](st::ending e) { ended.set_value(std::move(e)); });
  const st::ending e = ended.get_future().get();
  EXPECT_TRUE(e.internal_error);
  EXPECT_EQ(e.message.at("type"), "error");
  EXPECT_EQ(e.message.at("problem").at("status"), 500);
  // the server's insides are not shown
  EXPECT_EQ(e.message.dump().find("could not be made"), std::string::npos);
  c.service.jobs().cancel_all_and_join();
  EXPECT_EQ(body_of(c.get("/api/v1/simulations/" + live.simulation_id)).at("status"), "failed");
}

TEST(StreamService, BadInputIsAnErrorBeforeAnythingIsStored) {
  api_client c;
  json bad = hexagon_run(3);
  bad["duration"] = -1;
  st::start message{bad, 30.0, 1.0};
  auto clock = std::make_shared<st::pacer>(as_fast_as_possible());
  EXPECT_THROW((void)st::start_live(
                   c.service, message, clock,
                   [](const core::simulation_sample&, const core::desired_formation&, int) {},
                   [](st::ending) {}),
               std::exception);
  EXPECT_EQ(c.service.metrics().prometheus_text().find("formation_stream_producers_running 1"),
            std::string::npos);
}

// check_live refuses what start_live would, with the same problem, and
// stores and starts nothing either way.
TEST(StreamService, CheckLiveRefusesWhatAStartWouldAndStoresNothing) {
  api_client c;
  json unknown = hexagon_run(3);
  unknown["colour"] = "red";
  json mismatched = hexagon_run(3);
  mismatched["formation"] = {{"shape", {{"kind", "regular_polygon"}, {"n", 5}, {"side", 1}}}};
  json missing_transform = hexagon_run(3);
  missing_transform.erase("transform");
  missing_transform["transform_id"] = "tr_missing";
  for (const auto& [body, status, pointer] :
       {std::tuple{unknown, 422, "/colour"}, std::tuple{mismatched, 422, ""},
        std::tuple{missing_transform, 422, "/transform_id"}}) {
    try {
      st::check_live(c.service, body);
      ADD_FAILURE() << "accepted: " << body.dump();
    } catch (const api::api_error& e) {
      EXPECT_EQ(e.status(), status) << e.what();
      const json problem = api::problem_document(e);
      if (*pointer) {
        EXPECT_NE(problem.dump().find(pointer), std::string::npos) << problem.dump();
      }
    }
  }
  EXPECT_NO_THROW(st::check_live(c.service, hexagon_run(3)));
  EXPECT_EQ(body_of(c.get("/api/v1/simulations")).dump().find("\"id\""), std::string::npos);
  EXPECT_EQ(c.service.metrics().prometheus_text().find("formation_stream_producers_running 1"),
            std::string::npos);
}

}  // namespace
