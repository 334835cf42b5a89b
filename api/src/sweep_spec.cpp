#include "formation/api/sweep_spec.hpp"

#include <cmath>
#include <stdexcept>

#include "formation/api/problem.hpp"

namespace formation::api {
namespace {

constexpr std::size_t max_grid_pointers = 8;

std::vector<std::pair<std::string, std::vector<double>>> grid_of(const json& grid,
                                                                 const limits& bounds) {
  if (!grid.is_object() || grid.empty()) {
    throw invalid_field("/grid", "grid is an object of JSON pointers to arrays of numbers");
  }
  if (grid.size() > max_grid_pointers) {
    throw invalid_field("/grid",
                        "a grid varies at most " + std::to_string(max_grid_pointers) + " fields");
  }
  std::vector<std::pair<std::string, std::vector<double>>> out;
  double combinations = 1.0;
  for (const auto& [pointer, values] : grid.items()) {
    const std::string at = "/grid/" + pointer_token(pointer);
    if (pointer.empty() || pointer.front() != '/') {
      throw invalid_field(at,
                          "a grid's key is a JSON pointer into the simulation, such as "
                          "/avoidance/avoidance_radius");
    }
    try {
      (void)json::json_pointer(pointer);
    } catch (const json::exception&) {
      throw invalid_field(at, "not a JSON pointer (RFC 6901)");
    }
    auto numbers = field<std::vector<double>>(grid, pointer, "/grid");
    if (numbers.empty()) throw invalid_field(at, "give at least one value");
    combinations *= static_cast<double>(numbers.size());
    out.emplace_back(pointer, std::move(numbers));
  }
  if (combinations > static_cast<double>(bounds.max_sweep_runs)) {
    throw invalid_field("/grid", "the grid has " + std::to_string(std::llround(combinations)) +
                                     " combinations, over the limit of " +
                                     std::to_string(bounds.max_sweep_runs) +
                                     " runs per sweep (--max-sweep-runs)");
  }
  return out;
}

std::uint64_t splitmix64(std::uint64_t x) noexcept {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30U)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27U)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31U);
}

}  // namespace

std::uint64_t run_seed(std::uint64_t seed, std::int64_t index) noexcept {
  return splitmix64(splitmix64(seed) ^ static_cast<std::uint64_t>(index)) >> 11U;
}

std::int64_t sweep_spec::runs() const {
  if (count) return *count;
  std::int64_t n = 1;
  for (const auto& [pointer, values] : grid) n *= static_cast<std::int64_t>(values.size());
  return n;
}

sweep_spec::run sweep_spec::make_run(std::int64_t index) const {
  if (index < 0 || index >= runs()) throw std::out_of_range("no run " + std::to_string(index));
  run out{simulation, json::object()};
  if (count) {
    json random = json::object();
    if (const json* given = simulation.contains("initial") ? &simulation["initial"] : nullptr;
        given && given->is_object() && given->contains("random") &&
        (*given)["random"].is_object() && (*given)["random"].contains("radius")) {
      random["radius"] = (*given)["random"]["radius"];
    }
    random["seed"] = run_seed(seed, index);
    out.body["initial"] = {{"random", random}};
    out.parameters["seed"] = random["seed"];
    return out;
  }
  // Mixed radix, the last pointer fastest.
  std::int64_t rest = index;
  for (auto it = grid.rbegin(); it != grid.rend(); ++it) {
    const auto size = static_cast<std::int64_t>(it->second.size());
    const double value = it->second[static_cast<std::size_t>(rest % size)];
    rest /= size;
    out.body[json::json_pointer(it->first)] = value;
    out.parameters[it->first] = value;
  }
  return out;
}

json sweep_spec::request() const {
  json out = {{"simulation", simulation},
              {"convergence_threshold", convergence_threshold},
              {"store_trajectories", store_trajectories}};
  if (count) {
    out["count"] = *count;
    out["seed"] = seed;
    return out;
  }
  json g = json::object();
  for (const auto& [pointer, values] : grid) g[pointer] = values;
  out["grid"] = g;
  return out;
}

sweep_spec sweep_from_request(const json& body, const limits& bounds) {
  allow_only(
      body, {"simulation", "grid", "count", "seed", "convergence_threshold", "store_trajectories"});
  sweep_spec spec;
  if (!body.contains("simulation") || !body["simulation"].is_object()) {
    throw invalid_field("/simulation", "simulation is a POST /api/v1/simulations body");
  }
  spec.simulation = body["simulation"];
  const bool grid = body.contains("grid");
  if (grid == body.contains("count")) {
    throw invalid_field(grid ? "/count" : "/grid", "give either grid or count (with seed)");
  }
  if (grid) {
    if (body.contains("seed")) throw invalid_field("/seed", "seed goes with count");
    spec.grid = grid_of(body["grid"], bounds);
  } else {
    const auto count = field<std::int64_t>(body, "count");
    if (count < 1 || count > bounds.max_sweep_runs) {
      throw invalid_field("/count", "count is from 1 to " + std::to_string(bounds.max_sweep_runs) +
                                        " (--max-sweep-runs)");
    }
    spec.count = count;
    spec.seed = field<std::optional<std::uint64_t>>(body, "seed").value_or(1);
    const json& initial = spec.simulation.value("initial", json::object());
    if (initial.is_object() && initial.contains("positions")) {
      throw invalid_field("/simulation/initial/positions",
                          "a sweep of count runs draws every run's initial positions; give "
                          "initial.random.radius, or nothing");
    }
  }
  spec.convergence_threshold =
      field<std::optional<double>>(body, "convergence_threshold").value_or(1e-3);
  spec.store_trajectories = field<std::optional<bool>>(body, "store_trajectories").value_or(false);
  if (!(spec.convergence_threshold > 0.0)) {
    throw invalid_field("/convergence_threshold", "convergence_threshold is positive");
  }
  return spec;
}

}  // namespace formation::api
