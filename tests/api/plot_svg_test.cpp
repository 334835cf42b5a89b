// The trajectory plot (GET /api/v1/simulations/{id}/plot.svg): what it
// draws is what the run stored, in world coordinates, and it stays well
// formed and small whatever the data.
#include "formation/api/plot_svg.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <regex>

#include "api/api_test_support.hpp"
#include "api/svg_check.hpp"
#include "formation/core/formation.hpp"

namespace {

using namespace formation;
using formation::test::api_client;
using formation::test::body_of;
using formation::test::xml_problem;
using nlohmann::json;

// Agent i moves from (i, 0) to (i, 10) along a straight line; the error
// halves every sample.
api::trajectory_plot straight_lines(int n, int samples) {
  api::trajectory_plot p;
  p.title = "three <agents> & lines";
  for (int k = 0; k < samples; ++k) {
    const double t = 0.1 * k;
    core::cvector z(n);
    for (int i = 0; i < n; ++i) z[i] = {double(i), 10.0 * k / (samples - 1)};
    p.t.push_back(t);
    p.z.push_back(z);
    p.error.push_back(std::pow(0.5, k));
    p.min_distance.push_back(1.0);
  }
  p.desired_final = p.z.back();
  return p;
}

// The "x,y" pairs of the element that carries `attribute`.
std::vector<std::pair<double, double>> points_of(const std::string& svg,
                                                 const std::string& attribute) {
  const std::size_t at = svg.find(attribute);
  if (at == std::string::npos) return {};
  const std::size_t begin = svg.find("points=\"", at) + 8;
  const std::string list = svg.substr(begin, svg.find('"', begin) - begin);
  std::vector<std::pair<double, double>> out;
  const std::regex pair(R"(([-0-9.e+]+),([-0-9.e+]+))");
  for (auto it = std::sregex_iterator(list.begin(), list.end(), pair); it != std::sregex_iterator();
       ++it) {
    out.emplace_back(std::stod((*it)[1]), std::stod((*it)[2]));
  }
  return out;
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t i = text.find(what); i != std::string::npos; i = text.find(what, i + 1)) ++n;
  return n;
}

TEST(PlotSvg, DrawsEachAgentsPathInWorldCoordinates) {
  const std::string svg = api::svg_of(straight_lines(3, 11));
  ASSERT_EQ(xml_problem(svg), "");
  EXPECT_NE(svg.find("<svg xmlns=\"http://www.w3.org/2000/svg\""), std::string::npos);
  EXPECT_NE(svg.find("data-agents=\"3\""), std::string::npos);
  EXPECT_EQ(count(svg, "<polyline data-agent="), 3u);
  for (int i = 0; i < 3; ++i) {
    const auto path = points_of(svg, "<polyline data-agent=\"" + std::to_string(i) + "\"");
    ASSERT_EQ(path.size(), 11u) << "agent " << i;
    EXPECT_DOUBLE_EQ(path.front().first, i);
    EXPECT_DOUBLE_EQ(path.front().second, 0.0);
    EXPECT_DOUBLE_EQ(path.back().second, 10.0);
  }
  EXPECT_EQ(count(svg, "class=\"start\""), 3u);
  EXPECT_EQ(count(svg, "class=\"end\""), 3u);
  EXPECT_EQ(count(svg, "<rect data-agent="), 3u);  // the desired formation
  // The title is text, not markup.
  EXPECT_NE(svg.find("three &lt;agents&gt; &amp; lines"), std::string::npos);
}

TEST(PlotSvg, ErrorPanelIsLogarithmic) {
  const std::string svg = api::svg_of(straight_lines(2, 11));
  const auto error = points_of(svg, "id=\"error\"");
  ASSERT_EQ(error.size(), 11u);
  // Halving the error each sample moves the line by the same height each
  // time on a log scale (page y grows downwards).
  const double step = error[1].second - error[0].second;
  EXPECT_GT(step, 0.0);
  for (std::size_t k = 1; k < error.size(); ++k) {
    EXPECT_NEAR(error[k].second - error[k - 1].second, step, 0.02) << k;
    EXPECT_GT(error[k].first, error[k - 1].first);
  }
  EXPECT_NE(svg.find(">1e0<"), std::string::npos);
  EXPECT_NE(svg.find(">1e-3<"), std::string::npos);  // 0.5^10 ≈ 1e-3 is shown
}

TEST(PlotSvg, MarksTheRadiiOnlyWhenAvoidanceWasOn) {
  api::trajectory_plot p = straight_lines(2, 5);
  EXPECT_EQ(api::svg_of(p).find("r-line"), std::string::npos);
  p.avoidance_radius = 0.4;
  p.detection_radius = 1.5;
  const std::string svg = api::svg_of(p);
  EXPECT_NE(svg.find("id=\"r-line\""), std::string::npos);
  EXPECT_NE(svg.find("id=\"R-line\""), std::string::npos);
  EXPECT_NE(svg.find("r = 0.4"), std::string::npos);
  // R is above r on the page (smaller y), both inside the panel.
  const auto y_of = [&](const std::string& id) {
    const std::size_t at = svg.find("id=\"" + id + "\"");
    const std::size_t y1 = svg.find("y1=\"", at) + 4;
    return std::stod(svg.substr(y1));
  };
  EXPECT_LT(y_of("R-line"), y_of("r-line"));
}

TEST(PlotSvg, ZerosAndNonFiniteValuesKeepItWellFormed) {
  api::trajectory_plot p = straight_lines(2, 6);
  p.error.assign(p.error.size(), 0.0);
  p.error[3] = std::numeric_limits<double>::quiet_NaN();
  p.z[2][1] = {std::numeric_limits<double>::infinity(), 0.0};
  p.min_distance[1] = std::numeric_limits<double>::quiet_NaN();
  const std::string svg = api::svg_of(p);
  EXPECT_EQ(xml_problem(svg), "");
  EXPECT_EQ(svg.find("nan"), std::string::npos);
  EXPECT_EQ(svg.find("inf"), std::string::npos);
  EXPECT_EQ(points_of(svg, "<polyline data-agent=\"1\"").size(), 5u);  // the infinite one left out
  EXPECT_EQ(points_of(svg, "id=\"min-distance\"").size(), 5u);
  // An empty run is still a picture.
  EXPECT_EQ(xml_problem(api::svg_of(api::trajectory_plot{})), "");
}

TEST(PlotSvg, LongRunsAreDecimatedKeepingTheEnds) {
  const int samples = 20'000;
  const api::trajectory_plot p = straight_lines(2, samples);
  const std::string svg = api::svg_of(p);
  const auto path = points_of(svg, "<polyline data-agent=\"1\"");
  EXPECT_LE(path.size(), api::plot_max_points + 1);
  EXPECT_GE(path.size(), api::plot_max_points / 2);
  EXPECT_DOUBLE_EQ(path.front().second, 0.0);
  EXPECT_DOUBLE_EQ(path.back().second, 10.0);
  EXPECT_LT(svg.size(), 200'000u);
}

TEST(PlotSvg, StoredRunIsServedWithItsDesiredFormationAndRadii) {
  api_client c;
  json body = {{"transform", {{"kind", "paper_hexagon"}}},
               {"formation", {{"shape", {{"kind", "paper_hexagon"}, {"side", 2}}}}},
               {"avoidance", {{"detection_radius", 1.2}, {"avoidance_radius", 0.4}}},
               {"initial", {{"positions", json::array()}}},
               {"duration", 3},
               {"sample_interval", 0.25}};
  for (int i = 0; i < 6; ++i) body["initial"]["positions"].push_back({1.5 * i - 3.0, -4.0});
  const api::response created = c.post("/api/v1/simulations", body);
  ASSERT_EQ(created.status, 201) << created.body;
  const std::string id = body_of(created).at("id");

  const api::response r = c.get("/api/v1/simulations/" + id + "/plot.svg");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.content_type, "image/svg+xml");
  ASSERT_EQ(xml_problem(r.body), "");
  EXPECT_NE(r.body.find("data-agents=\"6\""), std::string::npos);
  EXPECT_NE(r.body.find("r = 0.4"), std::string::npos);
  EXPECT_NE(r.body.find("R = 1.2"), std::string::npos);

  // The paths are the stored trajectory, to the 6 digits written.
  const json trajectory = body_of(c.get("/api/v1/simulations/" + id + "/trajectory"));
  const json& z = trajectory.at("z");
  for (std::size_t i = 0; i < 6; ++i) {
    const auto path = points_of(r.body, "<polyline data-agent=\"" + std::to_string(i) + "\"");
    ASSERT_EQ(path.size(), z.size());
    for (std::size_t k = 0; k < z.size(); ++k) {
      EXPECT_NEAR(path[k].first, z[k][i][0].get<double>(), 1e-5 * (1 + std::abs(path[k].first)));
      EXPECT_NEAR(path[k].second, z[k][i][1].get<double>(), 1e-5 * (1 + std::abs(path[k].second)));
    }
  }
  // The squares are the paper's hexagon where it should be at t = 3.
  const core::cvector goal = core::desired_formation::paper_hexagon(2.0).desired(3.0).position;
  const std::regex square(
      R"rx(<rect data-agent="(\d)" x="([-0-9.e+]+)" y="([-0-9.e+]+)" width="([-0-9.e+]+)")rx");
  int squares = 0;
  for (auto it = std::sregex_iterator(r.body.begin(), r.body.end(), square);
       it != std::sregex_iterator(); ++it, ++squares) {
    const int i = std::stoi((*it)[1]);
    const double half = std::stod((*it)[4]) / 2;
    EXPECT_NEAR(std::stod((*it)[2]) + half, goal[i].real(), 1e-4) << i;
    EXPECT_NEAR(std::stod((*it)[3]) + half, goal[i].imag(), 1e-4) << i;
  }
  EXPECT_EQ(squares, 6);

  EXPECT_EQ(c.get("/api/v1/simulations/si_none/plot.svg").status, 404);
}

}  // namespace
