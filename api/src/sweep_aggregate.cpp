#include "formation/api/sweep_aggregate.hpp"

#include <algorithm>
#include <cmath>

namespace formation::api {
namespace {

constexpr int histogram_bins = 20;

// {p5, p50, p95, max} of the values, or null for none.
json distribution(std::vector<double> values) {
  if (values.empty()) return nullptr;
  std::sort(values.begin(), values.end());
  return {{"min", values.front()},
          {"p5", nearest_rank(values, 0.05)},
          {"p50", nearest_rank(values, 0.5)},
          {"p95", nearest_rank(values, 0.95)},
          {"max", values.back()}};
}

// Counts of the values in histogram_bins equal bins over [min, max].
json histogram(const std::vector<double>& values) {
  if (values.empty()) return nullptr;
  const auto [low, high] = std::minmax_element(values.begin(), values.end());
  const double width = (*high - *low) / histogram_bins;
  std::vector<long> counts(histogram_bins, 0);
  for (const double v : values) {
    const int bin =
        width > 0.0 ? std::min(histogram_bins - 1, static_cast<int>((v - *low) / width)) : 0;
    ++counts[static_cast<std::size_t>(bin)];
  }
  json edges = json::array();
  for (int i = 0; i <= histogram_bins; ++i) edges.push_back(*low + width * i);
  return {{"edges", edges}, {"counts", counts}};
}

}  // namespace

json sweep_run_result(std::int64_t index, const json& parameters,
                      const core::simulation_summary& summary, double wall_time_ms,
                      double convergence_threshold) {
  return {{"index", index},
          {"parameters", parameters},
          {"status", std::string(core::to_string(summary.stop))},
          {"converged", summary.final_error < convergence_threshold},
          {"final_error", summary.final_error},
          {"min_distance", summary.min_distance},
          {"collisions", summary.collisions},
          {"settling_time", summary.settling_time ? json(*summary.settling_time) : json(nullptr)},
          {"steps", summary.steps},
          {"wall_time_ms", wall_time_ms}};
}

json sweep_run_failure(std::int64_t index, const json& parameters, const std::string& status,
                       const std::string& detail) {
  return {{"index", index},
          {"parameters", parameters},
          {"status", status},
          {"converged", false},
          {"detail", detail}};
}

double nearest_rank(const std::vector<double>& sorted, double p) {
  const auto n = static_cast<double>(sorted.size());
  const auto rank = static_cast<std::size_t>(std::max(1.0, std::ceil(p * n)));
  return sorted[std::min(rank, sorted.size()) - 1];
}

json sweep_aggregate(const std::vector<json>& results) {
  long converged = 0, failed = 0, collided = 0, collisions = 0, unsettled = 0;
  std::vector<double> min_distance, settling, final_error;
  for (const json& r : results) {
    if (!r.is_object()) continue;
    if (r.value("converged", false)) ++converged;
    if (!r.contains("final_error")) {
      ++failed;
      continue;
    }
    const long c = r.value("collisions", 0L);
    collided += c > 0 ? 1 : 0;
    collisions += c;
    final_error.push_back(r["final_error"].get<double>());
    if (r["min_distance"].is_number()) min_distance.push_back(r["min_distance"].get<double>());
    if (r["settling_time"].is_number()) {
      settling.push_back(r["settling_time"].get<double>());
    } else {
      ++unsettled;
    }
  }
  const auto n = static_cast<long>(results.size());
  return {{"runs", n},
          {"converged", converged},
          {"converged_fraction",
           n > 0 ? json(static_cast<double>(converged) / static_cast<double>(n)) : json(nullptr)},
          {"failed", failed},
          {"runs_with_collisions", collided},
          {"collisions", collisions},
          {"min_distance", distribution(min_distance)},
          {"min_distance_histogram", histogram(min_distance)},
          {"settling_time", distribution(settling)},
          {"unsettled", unsettled},
          {"final_error", distribution(final_error)}};
}

}  // namespace formation::api
