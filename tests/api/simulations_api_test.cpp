// POST /api/v1/simulations (the paper's scenario end to end), the stored
// run, its trajectory as JSON and CSV, and POST /api/v1/potential.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <sstream>
#include <thread>

#include "api/api_test_support.hpp"
#include "formation/api/sqlite_store.hpp"
#include "support/matrix_near.hpp"

namespace {

using namespace formation;
using formation::test::api_client;
using formation::test::body_of;
using formation::test::header;
using nlohmann::json;

// Six agents on a line below the formation (the core tests' start).
json line_start() {
  json z = json::array();
  for (int i = 0; i < 6; ++i) z.push_back({1.5 * i - 3.0, -4.0});
  return z;
}

json paper_scenario(const std::string& domain) {
  return {{"transform", {{"kind", "paper_hexagon"}}},
          {"formation", {{"shape", {{"kind", "paper_hexagon"}, {"side", 2}}}}},
          {"avoidance", {{"detection_radius", 1}, {"avoidance_radius", 0.4}}},
          {"initial", {{"positions", line_start()}}},
          {"domain", domain},
          {"duration", 20},
          {"sample_interval", 0.5},
          {"tolerance", 1e-10}};
}

TEST(SimulationsApi, PaperScenarioRunsStoresAndAgreesAcrossDomains) {
  api_client c;
  const api::response r = c.post("/api/v1/simulations", paper_scenario("z"));
  ASSERT_EQ(r.status, 201) << r.body;
  const json run = body_of(r);
  EXPECT_EQ(run.at("status"), "completed");
  const json& s = run.at("summary");
  EXPECT_LT(s.at("final_error").get<double>(), 1e-5);  // unpolished D at rate 1 (the default)
  EXPECT_GT(s.at("min_distance").get<double>(), 0.4);
  EXPECT_EQ(s.at("collisions"), 0);
  EXPECT_GT(s.at("steps").get<long>(), 0);
  EXPECT_GE(s.at("wall_time_ms").get<double>(), 0.0);
  EXPECT_EQ(run.at("samples"), 41);
  EXPECT_NEAR(run.at("request").at("min_real_part").get<double>(), 1.0, 1e-8);
  const std::string id = run.at("id");
  EXPECT_EQ(header(r, "Location"), "/api/v1/simulations/" + id);
  EXPECT_EQ(body_of(c.get("/api/v1/simulations/" + id)), run);

  const json z_run = body_of(c.get("/api/v1/simulations/" + id + "/trajectory"));
  ASSERT_EQ(z_run.at("t").size(), 41u);
  const json xi_sim = body_of(c.post("/api/v1/simulations", paper_scenario("xi")));
  const json xi_run =
      body_of(c.get("/api/v1/simulations/" + xi_sim.at("id").get<std::string>() + "/trajectory"));
  for (std::size_t k = 0; k < 41; ++k) {
    const core::cvector a = z_run.at("z").at(k).get<core::cvector>();
    const core::cvector b = xi_run.at("z").at(k).get<core::cvector>();
    EXPECT_MATRIX_NEAR(b, a, 1e-6 * a.norm()) << "sample " << k;
  }
}

TEST(SimulationsApi, TrajectoryAsCsv) {
  api_client c;
  json body = paper_scenario("z");
  body["duration"] = 1;
  const json run = body_of(c.post("/api/v1/simulations", body));
  const api::response csv =
      c.get("/api/v1/simulations/" + run.at("id").get<std::string>() + "/trajectory?format=csv");
  ASSERT_EQ(csv.status, 200);
  EXPECT_EQ(csv.content_type, "text/csv");
  std::istringstream lines(csv.body);
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line, "t,agent,x,y,xi_re,xi_im");
  int count = 0;
  while (std::getline(lines, line)) ++count;
  EXPECT_EQ(count, 3 * 6);  // samples at 0, 0.5, 1
  EXPECT_EQ(c.get("/api/v1/simulations/si_none/trajectory").status, 404);
}

TEST(SimulationsApi, ByIdsWithStoredStabilizerAndDoubleIntegrator) {
  api_client c;
  const json t = body_of(c.post("/api/v1/transforms", {{"kind", "jacobi"}, {"n", 6}}));
  const json f = body_of(c.post("/api/v1/formations",
                                {{"shape", {{"kind", "regular_polygon"}, {"n", 6}, {"side", 2}}}}));
  const json s = body_of(c.post(
      "/api/v1/stabilizers", {{"transform_id", t.at("id")}, {"dynamics", "double"}, {"rate", 1}}));
  const api::response r =
      c.post("/api/v1/simulations", {{"stabilizer_id", s.at("id")},
                                     {"formation_id", f.at("id")},
                                     {"dynamics", "double"},
                                     {"initial", {{"random", {{"seed", 3}, {"radius", 5}}}}},
                                     {"duration", 60},
                                     {"sample_interval", 1}});
  ASSERT_EQ(r.status, 201) << r.body;
  const json run = body_of(r);
  EXPECT_EQ(run.at("status"), "completed");
  EXPECT_LT(run.at("summary").at("final_error").get<double>(), 1e-3);
  EXPECT_EQ(run.at("request").at("stabilizer_id"), s.at("id"));
  const json traj =
      body_of(c.get("/api/v1/simulations/" + run.at("id").get<std::string>() + "/trajectory"));
  EXPECT_TRUE(traj.contains("velocity"));
}

// rate, polish and gamma shape a stabilizer the server computes: beside a
// stored one they would be ignored, so each is refused with its pointer.
TEST(SimulationsApi, StabilizerOptionsBesideAStoredStabilizerAreRefused) {
  api_client c;
  const json s =
      body_of(c.post("/api/v1/stabilizers",
                     {{"transform", {{"kind", "jacobi"}, {"n", 4}}}, {"dynamics", "double"}}));
  for (const auto& [key, value] :
       {std::pair<const char*, json>{"rate", 2.0}, {"polish", false}, {"gamma", 3.0}}) {
    const api::response r =
        c.post("/api/v1/simulations",
               {{"stabilizer_id", s.at("id")},
                {"dynamics", "double"},
                {"formation", {{"shape", {{"kind", "regular_polygon"}, {"n", 4}, {"side", 2}}}}},
                {"duration", 1},
                {key, value}});
    EXPECT_EQ(r.status, 422) << key << ": " << r.body;
    EXPECT_EQ(body_of(r).at("errors").at(0).at("pointer"), std::string("/") + key) << r.body;
  }
}

// The error's growth rate between two windows of a stored run, from the
// envelope (the largest error in each 10 s window): the slow modes are
// oscillating pairs, whose error at a single time depends on the phase.
double growth_rate(const json& trajectory, double from, double to) {
  double e_from = 0, e_to = 0;
  for (std::size_t k = 0; k < trajectory.at("t").size(); ++k) {
    const double t = trajectory.at("t")[k].get<double>();
    const double e = trajectory.at("error")[k].get<double>();
    if (t > from - 10 && t <= from) e_from = std::max(e_from, e);
    if (t > to - 10 && t <= to) e_to = std::max(e_to, e);
  }
  return std::log(e_to / e_from) / (to - from);
}

// Max Re of the double integrator's 2n closed-loop eigenvalues,
// [[0, I], [−Φ⁻¹D₁, −Φ⁻¹D₂]], solved here with Eigen apart from the server.
double closed_loop_growth(const json& phi_rows, const core::cvector& d1, const core::cvector& d2) {
  const Eigen::Index n = d1.size();
  core::cmatrix phi(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      phi(i, j) =
          phi_rows[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)].get<core::complex>();
    }
  }
  const core::cmatrix a = phi.inverse();
  core::cmatrix m = core::cmatrix::Zero(2 * n, 2 * n);
  m.topRightCorner(n, n).setIdentity();
  m.bottomLeftCorner(n, n) = -a * d1.asDiagonal();
  m.bottomRightCorner(n, n) = -a * d2.asDiagonal();
  return Eigen::ComplexEigenSolver<core::cmatrix>(m).eigenvalues().real().maxCoeff();
}

// The caller's D₁ with D₂ = γD₁ either side of γ_min is simulated as given:
// above it the error decays, below it grows, at the rate of the closed
// loop's rightmost eigenvalue (docs/mathematics.md §3).
TEST(SimulationsApi, CallersGainsAreSimulatedAsGivenStableOrNot) {
  api_client c;
  const json t = body_of(c.post("/api/v1/transforms", {{"kind", "jacobi"}, {"n", 6}}));
  const json s = body_of(c.post(
      "/api/v1/stabilizers",
      {{"transform_id", t.at("id")}, {"dynamics", "double"}, {"rate", 1}, {"pairing", "given"}}));
  const core::cvector d1 = s.at("d").get<core::cvector>();
  const double gamma_min = s.at("gamma_min").get<double>();
  ASSERT_GT(gamma_min, 0.0);
  const auto run_with = [&](double gamma) {
    const api::response r =
        c.post("/api/v1/simulations",
               {{"transform_id", t.at("id")},
                {"formation", {{"shape", {{"kind", "regular_polygon"}, {"n", 6}, {"side", 2}}}}},
                {"dynamics", "double"},
                {"d", s.at("d")},
                {"gamma", gamma},
                {"initial", {{"random", {{"seed", 3}, {"radius", 5}}}}},
                {"duration", 80},
                {"sample_interval", 0.25}});
    EXPECT_EQ(r.status, 201) << r.body;
    return body_of(r);
  };
  for (const double factor : {0.9, 1.1}) {
    const double gamma = factor * gamma_min;
    const json run = run_with(gamma);
    EXPECT_EQ(run.at("request").at("stable").get<bool>(), factor > 1) << factor;
    EXPECT_EQ(run.at("request").at("d2").get<core::cvector>(), (gamma * d1).eval());
    const double expected = closed_loop_growth(t.at("matrix"), d1, gamma * d1);
    EXPECT_EQ(expected > 0, factor < 1) << expected;
    const json trajectory =
        body_of(c.get("/api/v1/simulations/" + run.at("id").get<std::string>() + "/trajectory"));
    EXPECT_NEAR(growth_rate(trajectory, 40, 80), expected, 0.2 * std::abs(expected)) << factor;
  }
}

TEST(SimulationsApi, CallersGainsAreChecked) {
  api_client c;
  auto pointer_of = [&](json body) {
    const api::response r = c.post("/api/v1/simulations", body);
    EXPECT_EQ(r.status, 422) << r.body;
    return body_of(r).at("errors").at(0).at("pointer").get<std::string>();
  };
  const json ok = paper_scenario("z");
  json b = ok;
  b["d"] = {1, 2, 3};
  EXPECT_EQ(pointer_of(b), "/d");
  b = ok;
  b["d2"] = {1, 1, 1, 1, 1, 1};
  EXPECT_EQ(pointer_of(b), "/d2");  // without d
  b["d"] = {1, 1, 1, 1, 1, 1};
  EXPECT_EQ(pointer_of(b), "/d2");  // single integrators have none
  b.erase("d2");
  b["dynamics"] = "double";
  EXPECT_EQ(pointer_of(b), "/d2");  // neither d2 nor gamma
  b["d2"] = {1, 1, 1};
  EXPECT_EQ(pointer_of(b), "/d2");
  b.erase("d2");
  b["gamma"] = 2;
  b["rate"] = 1;  // shapes a computed stabilizer: meaningless with d
  EXPECT_EQ(pointer_of(b), "/rate");
  // an unstable single-integrator D runs, and its error grows
  json unstable = ok;
  unstable["d"] = {-1, -1, -1, -1, -1, -1};
  unstable.erase("avoidance");
  unstable["duration"] = 6;  // grows like e^{0.87 t} (Re of an eigenvalue of Φ⁻¹)
  const api::response r = c.post("/api/v1/simulations", unstable);
  ASSERT_EQ(r.status, 201) << r.body;
  const json run = body_of(r);
  EXPECT_FALSE(run.at("request").at("stable").get<bool>());
  const json trajectory =
      body_of(c.get("/api/v1/simulations/" + run.at("id").get<std::string>() + "/trajectory"));
  EXPECT_GT(trajectory.at("error").back().get<double>(),
            10 * trajectory.at("error").front().get<double>());
}

TEST(SimulationsApi, BadRequestsNameTheField) {
  api_client c;
  auto pointer_of = [&](json body) {
    const api::response r = c.post("/api/v1/simulations", body);
    EXPECT_EQ(r.status, 422) << r.body;
    return body_of(r).at("errors").at(0).at("pointer").get<std::string>();
  };
  json ok = paper_scenario("z");
  json b = ok;
  b["avoidance"]["avoidance_radius"] = 2;
  EXPECT_EQ(pointer_of(b), "/avoidance/detection_radius");
  b = ok;
  b["tolerance"] = 0;
  EXPECT_EQ(pointer_of(b), "/tolerance");
  b = ok;
  b["initial"]["positions"].erase(0);
  EXPECT_EQ(pointer_of(b), "/initial/positions");
  b = ok;
  b["formation"] = {{"shape", {{"kind", "regular_polygon"}, {"n", 5}}}};
  EXPECT_EQ(pointer_of(b), "/formation");
  b = ok;
  b["domain"] = "w";
  EXPECT_EQ(pointer_of(b), "/domain");
  b = ok;
  b["sample_interval"] = 1e-9;
  EXPECT_EQ(pointer_of(b), "/sample_interval");
  b = ok;
  b.erase("formation");
  EXPECT_EQ(pointer_of(b), "/formation");
  // what the core refuses, named by the JSON field it came from
  b = ok;
  b["avoidance"]["avoidance_radius"] = 0;
  EXPECT_EQ(pointer_of(b), "/avoidance/avoidance_radius");
  b = ok;
  b.erase("initial");
  b["initial"] = {{"random", {{"radius", 0.05}, {"seed", 3}}}};
  EXPECT_EQ(pointer_of(b), "/initial/random/radius");  // six agents 0.6 apart do not fit
  b["initial"]["random"]["radius"] = -1;
  EXPECT_EQ(pointer_of(b), "/initial/random/radius");
  // fields of the wrong type that the admission estimate reads first
  b = ok;
  b["dynamics"] = {{"kind", "double"}};
  EXPECT_EQ(pointer_of(b), "/dynamics");
  b = ok;
  b["transform"]["kind"] = 5;
  EXPECT_EQ(pointer_of(b), "/transform/kind");
  b = ok;
  b["transform"] = {{"kind", "jacobi"}, {"n", 6}, {"order", {5, 0, 1, 2, 3, 4}}};
  b["transform"]["kind"] = json::array({"jacobi"});
  EXPECT_EQ(pointer_of(b), "/transform/kind");
}

TEST(PotentialApi, MatrixOfPotentialInBothDomains) {
  api_client c;
  // two agents 0.7 apart inside R = 1: p = 4(R²−r²)(d²−R²)/(d²−r²)³ (docs/mathematics.md §4)
  const double d2 = 0.49;
  const double p = 4 * (1 - 0.16) * (d2 - 1) / std::pow(d2 - 0.16, 3);
  const api::response r = c.post(
      "/api/v1/potential", {{"transform", {{"kind", "jacobi"}, {"n", 3}}},
                            {"positions", {{0, 0}, {0.7, 0}, {5, 5}}},
                            {"avoidance", {{"detection_radius", 1}, {"avoidance_radius", 0.4}}}});
  ASSERT_EQ(r.status, 200) << r.body;
  const json body = body_of(r);
  const core::cmatrix pz = body.at("p_z").get<core::cmatrix>();
  EXPECT_NEAR(pz(0, 1).real(), -p, 1e-12);
  EXPECT_NEAR(pz(0, 0).real(), p, 1e-12);
  EXPECT_NEAR(std::abs(pz(2, 2)), 0.0, 1e-15);
  // u_a = −P_z z: agent 0 is pushed away from agent 1 (to −x)
  EXPECT_LT(body.at("input_z").at(0).at(0).get<double>(), 0.0);
  EXPECT_EQ(body.at("p_xi").size(), 3u);
  EXPECT_NEAR(body.at("min_distance").get<double>(), 0.7, 1e-12);
  const api::response bad = c.post(
      "/api/v1/potential", {{"transform", {{"kind", "jacobi"}, {"n", 3}}},
                            {"positions", {{0, 0}, {0.7, 0}}},
                            {"avoidance", {{"detection_radius", 1}, {"avoidance_radius", 0.4}}}});
  EXPECT_EQ(bad.status, 422);
  EXPECT_EQ(body_of(bad).at("errors").at(0).at("pointer"), "/positions");
  const api::response radii = c.post(
      "/api/v1/potential", {{"transform", {{"kind", "jacobi"}, {"n", 3}}},
                            {"positions", {{0, 0}, {0.7, 0}, {5, 5}}},
                            {"avoidance", {{"detection_radius", 0.3}, {"avoidance_radius", 0.4}}}});
  EXPECT_EQ(radii.status, 422);
  EXPECT_EQ(body_of(radii).at("errors").at(0).at("pointer"), "/avoidance/detection_radius");
}

}  // namespace

namespace {

// A service whose budget is 0 ms: every run answers 202 and goes on.
struct background_client {
  api::sqlite_store db{":memory:"};
  api::service service{db, [] {
                         api::limits l;
                         l.sync_budget_ms = 0;
                         return l;
                       }()};
  api::response call(const std::string& method, const std::string& target, const json& body = {}) {
    return service.handle({method, target, "application/json", body.is_null() ? "" : body.dump()});
  }
};

json long_run() {
  json body = paper_scenario("z");
  body["duration"] = 2000;  // long enough to be caught running
  body["sample_interval"] = 1;
  return body;
}

TEST(SimulationsApi, LongRunsAnswer202AndShowProgressUntilDone) {
  background_client c;
  json body = paper_scenario("z");
  body["duration"] = 400;  // about 0.1 s of work: still running when the budget (0) is up
  body["sample_interval"] = 1;
  const api::response r = c.call("POST", "/api/v1/simulations", body);
  ASSERT_EQ(r.status, 202) << r.body;
  const std::string location = header(r, "Location");
  EXPECT_EQ(body_of(r).at("status"), "running");
  json doc;
  bool saw_progress = false;
  for (int i = 0; i < 6000; ++i) {
    doc = body_of(c.call("GET", location));
    if (doc.at("status") != "running") break;
    const double p = doc.at("progress").get<double>();
    saw_progress |= p > 0.0 && p < 1.0;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_TRUE(saw_progress);
  EXPECT_EQ(doc.at("status"), "completed");
  EXPECT_DOUBLE_EQ(doc.at("progress").get<double>(), 1.0);
  EXPECT_LT(doc.at("summary").at("final_error").get<double>(), 1e-5);
  EXPECT_EQ(c.call("GET", location + "/trajectory").status, 200);
}

TEST(SimulationsApi, DeleteCancelsARunningSimulation) {
  background_client c;
  const api::response r = c.call("POST", "/api/v1/simulations", long_run());
  ASSERT_EQ(r.status, 202) << r.body;
  const std::string location = header(r, "Location");
  // Once it integrates (a cancel before that leaves nothing to keep).
  for (int i = 0; i < 2000 && body_of(c.call("GET", location)).value("progress", 0.0) == 0.0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  const api::response cancelled = c.call("DELETE", location);
  ASSERT_EQ(cancelled.status, 200) << cancelled.body;
  const json doc = body_of(cancelled);
  EXPECT_EQ(doc.at("status"), "cancelled");
  EXPECT_LT(doc.at("progress").get<double>(), 1.0);
  EXPECT_EQ(c.call("GET", location + "/trajectory").status, 200);  // what was computed is kept
  EXPECT_EQ(c.call("DELETE", location).status, 204);               // a finished run is deleted
  EXPECT_EQ(c.call("GET", location).status, 404);
}

TEST(SimulationsApi, ConcurrentRunsAreLimited) {
  api::sqlite_store db(":memory:");
  api::limits l;
  l.sync_budget_ms = 0;
  l.max_concurrent_simulations = 1;
  api::service service(db, l);
  auto post = [&] {
    return service.handle({"POST", "/api/v1/simulations", "application/json", long_run().dump()});
  };
  const api::response first = post();
  ASSERT_EQ(first.status, 202) << first.body;
  const api::response second = post();
  EXPECT_EQ(second.status, 503) << second.body;
  EXPECT_EQ(header(second, "Retry-After"), "1");
  // the service's destructor cancels and joins the first run
}

// What the server's shutdown does after its grace (server/src/main.cpp):
// every job asked to stop with the shutdown's cause.
void stop_for_shutdown(background_client& c) {
  c.service.jobs().cancel_all_and_join(api::simulation_jobs::stop_cause::shutdown);
}

void wait_for_progress(background_client& c, const std::string& location) {
  for (int i = 0; i < 2000 && body_of(c.call("GET", location)).value("progress", 0.0) == 0.0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

// A run the shutdown stops while it integrates keeps what it computed, as a
// DELETE's does, but is stored "interrupted", as start-up marks the runs an
// earlier process left running.
TEST(SimulationsApi, ARunStoppedByTheShutdownIsStoredInterruptedNotCancelled) {
  background_client c;
  const api::response r = c.call("POST", "/api/v1/simulations", long_run());
  ASSERT_EQ(r.status, 202) << r.body;
  const std::string location = header(r, "Location");
  wait_for_progress(c, location);
  stop_for_shutdown(c);
  const json doc = body_of(c.call("GET", location));
  EXPECT_EQ(doc.at("status"), "interrupted") << doc.dump();
  EXPECT_NE(doc.at("detail").get<std::string>().find("server stopped"), std::string::npos);
  EXPECT_GT(doc.at("progress").get<double>(), 0.0);
  EXPECT_LT(doc.at("progress").get<double>(), 1.0);
  EXPECT_EQ(c.call("GET", location + "/trajectory").status, 200);
}

// Stopped before its first sample (the pre-run checks of 8 million samples'
// formation take seconds): no summary, and "interrupted" too.
TEST(SimulationsApi, ARunStoppedByTheShutdownBeforeItSamplesIsStoredInterrupted) {
  api::sqlite_store db(":memory:");
  api::limits l;
  l.sync_budget_ms = 0;
  l.max_samples = 3'000'000;
  l.max_sample_agents = 100'000'000;
  json body = paper_scenario("z");
  body["duration"] = 1e6;
  body["sample_interval"] = 0.5;
  api::service service(db, l);
  const api::response r =
      service.handle({"POST", "/api/v1/simulations", "application/json", body.dump()});
  ASSERT_EQ(r.status, 202) << r.body;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  service.jobs().cancel_all_and_join(api::simulation_jobs::stop_cause::shutdown);
  const json doc = body_of(service.handle({"GET", header(r, "Location"), "", ""}));
  EXPECT_EQ(doc.at("status"), "interrupted") << doc.dump();
  EXPECT_FALSE(doc.contains("summary")) << doc.dump();
  EXPECT_NE(doc.at("detail").get<std::string>().find("server stopped"), std::string::npos);
}

// The first request to stop a run decides: a client's DELETE before the
// shutdown stays "cancelled"; a run started once the shutdown has begun is
// stopped at once, as "interrupted".
TEST(SimulationsApi, TheFirstStopDecidesAndRunsStartedDuringTheShutdownStopAtOnce) {
  background_client c;
  const api::response first = c.call("POST", "/api/v1/simulations", long_run());
  ASSERT_EQ(first.status, 202) << first.body;
  const std::string location = header(first, "Location");
  wait_for_progress(c, location);
  const auto job = c.service.jobs().find(body_of(first).at("id"));
  ASSERT_NE(job, nullptr);
  job->request_cancel();  // a DELETE's cancel, not yet seen by the run
  stop_for_shutdown(c);
  EXPECT_EQ(body_of(c.call("GET", location)).at("status"), "cancelled");

  // stopped at once, it may end before the (zero) budget is looked at: 201
  const api::response late = c.call("POST", "/api/v1/simulations", long_run());
  ASSERT_TRUE(late.status == 202 || late.status == 201) << late.body;
  c.service.jobs().join_all();
  const json doc = body_of(c.call("GET", header(late, "Location")));
  EXPECT_EQ(doc.at("status"), "interrupted") << doc.dump();
}

TEST(SimulationsApi, RunsLeftRunningByAnEarlierServerAreMarkedInterrupted) {
  api::sqlite_store db(":memory:");
  const std::string id = db.create("simulations", {{"status", "running"}, {"progress", 0.3}});
  const api::service service(db);
  const json doc = body_of(service.handle({"GET", "/api/v1/simulations/" + id, "", ""}));
  EXPECT_EQ(doc.at("status"), "interrupted");
}

}  // namespace
