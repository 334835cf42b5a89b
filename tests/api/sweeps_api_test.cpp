// POST /api/v1/sweeps end to end on SQLite: every run is the simulation
// POST /api/v1/simulations computes for the same body, results page and
// export as CSV, a sweep is cancelled and deleted, cancelling stops the run
// being computed, a bad run is refused
// before anything is queued or recorded as failed, and two servers sharing
// a database record each run once, with the aggregate one server gives.
#include <gtest/gtest.h>

#include <chrono>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "api_test_support.hpp"
#include "formation/api/service.hpp"
#include "formation/api/sqlite_store.hpp"
#include "support/scratch_directory.hpp"

namespace {

using namespace formation;
using formation::test::body_of;
using formation::test::header;
using nlohmann::json;

json hexagon(double avoidance_radius, double detection_radius) {
  json z = json::array();
  for (int i = 0; i < 6; ++i) z.push_back({1.5 * i - 3.75, -4.0});
  return {{"transform", {{"kind", "paper_hexagon"}}},
          {"formation", {{"shape", {{"kind", "paper_hexagon"}, {"side", 2}}}}},
          {"avoidance",
           {{"detection_radius", detection_radius}, {"avoidance_radius", avoidance_radius}}},
          {"initial", {{"positions", z}}},
          {"duration", 10},
          {"sample_interval", 0.5}};
}

json grid_sweep(const json& radii) {
  return {{"simulation", hexagon(0.4, 1.0)},
          {"grid",
           {{"/avoidance/avoidance_radius", radii}, {"/avoidance/detection_radius", {1.0, 1.5}}}}};
}

json count_sweep(int count) {
  json sim = hexagon(0.4, 1.0);
  sim["initial"] = {{"random", {{"radius", 5.0}}}};
  return {{"simulation", sim}, {"count", count}, {"seed", 11}};
}

struct server {
  explicit server(const std::string& path, int workers = 1)
      : db(path), service(db, bounds(workers), {"server-" + std::to_string(next_name()), 10.0}) {}
  static api::limits bounds(int workers) {
    api::limits l;
    l.sweep_workers = workers;
    return l;
  }
  static int next_name() {
    static int n = 0;
    return ++n;
  }
  api::response call(const std::string& method, const std::string& target, const json& body = {}) {
    return service.handle({method, target, "application/json", body.is_null() ? "" : body.dump()});
  }
  // The sweep once no run is queued or computing (or after 60 s).
  json finished(const std::string& location) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    json doc;
    do {
      doc = body_of(call("GET", location));
      if (doc.at("status") != "running") break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    } while (std::chrono::steady_clock::now() < until);
    return doc;
  }
  api::sqlite_store db;
  api::service service;
};

TEST(SweepsApi, EachRunIsTheSimulationOfItsBody) {
  server s(":memory:");
  const api::response started = s.call("POST", "/api/v1/sweeps", grid_sweep({0.3, 0.4}));
  ASSERT_EQ(started.status, 202) << started.body;
  EXPECT_EQ(body_of(started).at("runs"), 4);
  const json sweep = s.finished(header(started, "Location"));
  EXPECT_EQ(sweep.at("status"), "completed");
  EXPECT_EQ(sweep.at("counts").at("done"), 4);
  EXPECT_EQ(sweep.at("progress"), 1.0);
  EXPECT_EQ(sweep.at("aggregate").at("runs"), 4);
  const json runs = body_of(s.call("GET", header(started, "Location") + "/runs"));
  ASSERT_EQ(runs.at("items").size(), 4u);
  const double radii[] = {0.3, 0.3, 0.4, 0.4};
  const double detection[] = {1.0, 1.5, 1.0, 1.5};
  for (int i = 0; i < 4; ++i) {
    const json& r = runs["items"][static_cast<std::size_t>(i)];
    EXPECT_EQ(r.at("index"), i);
    EXPECT_EQ(r.at("parameters"), json({{"/avoidance/avoidance_radius", radii[i]},
                                        {"/avoidance/detection_radius", detection[i]}}));
    const api::response alone =
        s.call("POST", "/api/v1/simulations", hexagon(radii[i], detection[i]));
    ASSERT_EQ(alone.status, 201) << alone.body;
    const json summary = body_of(alone).at("summary");
    EXPECT_EQ(r.at("status"), "completed");
    EXPECT_EQ(r.at("final_error"), summary.at("final_error")) << i;
    EXPECT_EQ(r.at("min_distance"), summary.at("min_distance")) << i;
    EXPECT_EQ(r.at("collisions"), summary.at("collisions")) << i;
    EXPECT_EQ(r.at("settling_time"), summary.at("settling_time")) << i;
    EXPECT_EQ(r.at("converged"), summary.at("final_error").get<double>() < 1e-3) << i;
  }
}

TEST(SweepsApi, StoredTrajectoriesAreSimulationsOfTheirOwn) {
  server s(":memory:");
  json body = grid_sweep({0.3, 0.4});
  body["store_trajectories"] = true;
  const api::response started = s.call("POST", "/api/v1/sweeps", body);
  ASSERT_EQ(started.status, 202) << started.body;
  const std::string location = header(started, "Location");
  ASSERT_EQ(s.finished(location).at("status"), "completed");
  const json runs = body_of(s.call("GET", location + "/runs"));
  ASSERT_EQ(runs.at("items").size(), 4u);
  for (const json& r : runs.at("items")) {
    const std::string id = r.at("simulation_id");
    const json doc = body_of(s.call("GET", "/api/v1/simulations/" + id));
    EXPECT_EQ(doc.at("status"), "completed") << doc;
    EXPECT_EQ(doc.at("sweep"), json({{"id", body_of(started).at("id")}, {"index", r.at("index")}}));
    EXPECT_EQ(doc.at("summary").at("min_distance"), r.at("min_distance"));
    EXPECT_EQ(doc.at("request").at("avoidance").at("avoidance_radius"),
              r.at("parameters").at("/avoidance/avoidance_radius"));
    api::response pieces = s.call("GET", "/api/v1/simulations/" + id + "/trajectory");
    pieces.body = api::whole_body(pieces);  // as the transport sends it
    const json trajectory = body_of(pieces);
    EXPECT_EQ(trajectory.at("t").size(), doc.at("samples").get<std::size_t>());
    EXPECT_FALSE(s.db.lease_of(id).has_value());
  }
  EXPECT_FALSE(
      body_of(s.call("GET", location + "/runs?limit=1")).at("items")[0].contains("detail"));
}

TEST(SweepsApi, RunsArePagedAndExportedAsCsv) {
  server s(":memory:");
  const api::response started = s.call("POST", "/api/v1/sweeps", grid_sweep({0.3, 0.4}));
  ASSERT_EQ(started.status, 202) << started.body;
  const std::string location = header(started, "Location");
  (void)s.finished(location);
  const json first = body_of(s.call("GET", location + "/runs?limit=3"));
  ASSERT_EQ(first.at("items").size(), 3u);
  const json rest = body_of(s.call("GET", first.at("next").get<std::string>()));
  ASSERT_EQ(rest.at("items").size(), 1u);
  EXPECT_EQ(rest["items"][0].at("index"), 3);
  EXPECT_FALSE(rest.contains("next"));
  EXPECT_EQ(s.call("GET", location + "/runs?after=x").status, 400);
  EXPECT_EQ(s.call("GET", location + "/runs?format=xml").status, 400);

  const api::response csv = s.call("GET", location + "/runs?format=csv");
  ASSERT_EQ(csv.status, 200);
  EXPECT_EQ(csv.content_type, "text/csv");
  std::istringstream lines(csv.body);
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line,
            "index,\"/avoidance/avoidance_radius\",\"/avoidance/detection_radius\",status,"
            "converged,final_error,min_distance,collisions,settling_time,steps,wall_time_ms,"
            "detail");
  int rows = 0;
  while (std::getline(lines, line)) {
    EXPECT_EQ(line.rfind(std::to_string(rows) + ",", 0), 0u) << line;
    ++rows;
  }
  EXPECT_EQ(rows, 4);
  const json listed = body_of(s.call("GET", "/api/v1/sweeps"));
  ASSERT_EQ(listed.at("items").size(), 1u);
  EXPECT_EQ(listed["items"][0],
            json({{"id", body_of(started).at("id")}, {"runs", 4}, {"kind", "grid"}}));
}

TEST(SweepsApi, ASweepIsCancelledThenDeleted) {
  server s(":memory:", 0);  // no worker: every run stays queued
  const api::response started = s.call("POST", "/api/v1/sweeps", count_sweep(20));
  ASSERT_EQ(started.status, 202) << started.body;
  const std::string location = header(started, "Location");
  EXPECT_EQ(body_of(s.call("GET", location)).at("counts").at("queued"), 20);
  const api::response cancelled = s.call("DELETE", location);
  ASSERT_EQ(cancelled.status, 200) << cancelled.body;
  EXPECT_EQ(body_of(cancelled).at("status"), "cancelled");
  EXPECT_EQ(body_of(cancelled).at("counts").at("cancelled"), 20);
  EXPECT_EQ(body_of(cancelled).at("progress"), 1.0);
  EXPECT_EQ(s.call("DELETE", location).status, 204);
  EXPECT_EQ(s.call("GET", location).status, 404);
  EXPECT_EQ(s.call("GET", location + "/runs").status, 404);
}

// A run that computes for minutes (40 agents with avoidance in the given
// pairing's stiff loop, 10⁵ s): cancelling its sweep stops it.
TEST(SweepsApi, CancellingASweepStopsTheRunItIsComputing) {
  server s(":memory:");
  json slow = {{"transform", {{"kind", "jacobi"}, {"n", 40}}},
               {"pairing", "given"},
               {"formation", {{"shape", {{"kind", "regular_polygon"}, {"n", 40}, {"side", 1.0}}}}},
               {"avoidance", {{"detection_radius", 1.0}, {"avoidance_radius", 0.4}}},
               {"initial", {{"random", {{"radius", 10.0}}}}},
               {"duration", 100000},
               {"sample_interval", 100}};
  const api::response started =
      s.call("POST", "/api/v1/sweeps", {{"simulation", slow}, {"count", 2}, {"seed", 3}});
  ASSERT_EQ(started.status, 202) << started.body;
  const std::string location = header(started, "Location");
  const auto counts = [&] { return body_of(s.call("GET", location)).at("counts"); };
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (counts().at("running") == 0 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ(counts().at("running"), 1);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // well into the run
  ASSERT_EQ(s.call("DELETE", location).status, 200);
  while (counts().at("running") != 0 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const json done = body_of(s.call("GET", location));
  EXPECT_EQ(done.at("counts"), json({{"queued", 0}, {"running", 0}, {"done", 1}, {"cancelled", 1}}))
      << done.dump();
  const json runs = body_of(s.call("GET", location + "/runs"));
  ASSERT_EQ(runs.at("items").size(), 1U) << runs.dump();
  EXPECT_EQ(runs.at("items")[0].at("status"), "cancelled") << runs.dump();
  EXPECT_EQ(runs.at("items")[0].at("detail"), "the sweep was cancelled while this run computed");
}

TEST(SweepsApi, ABadFirstOrLastRunIsRefusedAndAnotherRecordedAsFailed) {
  server s(":memory:");
  const api::response refused = s.call("POST", "/api/v1/sweeps", grid_sweep({0.3, 2.0}));
  ASSERT_EQ(refused.status, 422) << refused.body;
  const json problem = body_of(refused);
  EXPECT_EQ(
      problem.at("errors").at(0).at("pointer").get<std::string>().rfind("/simulation/avoidance", 0),
      0u)
      << problem;
  EXPECT_NE(problem.at("detail").get<std::string>().find("run 3"), std::string::npos) << problem;
  EXPECT_TRUE(body_of(s.call("GET", "/api/v1/sweeps")).at("items").empty());

  // an avoidance radius of 2.0 is over both detection radii: runs 2 and 3
  // fail, between a good first and a good last run
  const api::response started = s.call("POST", "/api/v1/sweeps", grid_sweep({0.3, 2.0, 0.4}));
  ASSERT_EQ(started.status, 202) << started.body;
  const json sweep = s.finished(header(started, "Location"));
  EXPECT_EQ(sweep.at("aggregate").at("failed"), 2);
  EXPECT_EQ(sweep.at("aggregate").at("runs"), 6);
  const json runs = body_of(s.call("GET", header(started, "Location") + "/runs"));
  for (const std::size_t i : {2u, 3u}) {
    EXPECT_EQ(runs["items"][i].at("status"), "failed");
    EXPECT_NE(runs["items"][i].at("detail").get<std::string>().find("radius"), std::string::npos);
  }
  EXPECT_EQ(runs["items"][4].at("status"), "completed");
}

TEST(SweepsApi, ServersSharingADatabaseRecordEachRunOnceWithTheSameAggregate) {
  const formation::test::scratch_directory dir("formation-sweeps");
  const std::string path = (dir.path() / "formation.sqlite").string();
  json shared_aggregate;
  {
    server a(path, 2);
    server b(path, 2);
    const api::response started = a.call("POST", "/api/v1/sweeps", count_sweep(40));
    ASSERT_EQ(started.status, 202) << started.body;
    const std::string location = header(started, "Location");
    const json sweep = b.finished(location);
    ASSERT_EQ(sweep.at("status"), "completed");
    shared_aggregate = sweep.at("aggregate");
    const json runs = body_of(b.call("GET", location + "/runs?limit=500"));
    std::set<int> indices;
    for (const json& r : runs.at("items")) indices.insert(r.at("index").get<int>());
    EXPECT_EQ(indices.size(), 40u);
    EXPECT_EQ(*indices.rbegin(), 39);
  }
  server alone(":memory:", 1);
  const api::response started = alone.call("POST", "/api/v1/sweeps", count_sweep(40));
  ASSERT_EQ(started.status, 202) << started.body;
  EXPECT_EQ(alone.finished(header(started, "Location")).at("aggregate"), shared_aggregate);
  EXPECT_EQ(shared_aggregate.at("runs"), 40);
}

}  // namespace
