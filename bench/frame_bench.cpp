// The cost of encoding one stream frame (docs/performance.md): the text
// writer the server uses (api::stream::frame) against the same frame built
// as an nlohmann::json DOM and dumped, which is what it used first.
#include <benchmark/benchmark.h>

#include <random>

#include "formation/api/json_codec.hpp"
#include "formation/api/stream_protocol.hpp"

namespace {

using namespace formation;

core::simulation_sample random_sample(int n) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 10.0);
  core::simulation_sample s;
  s.t = 12.345678901234;
  s.z.resize(n);
  s.xi.resize(n);
  for (int i = 0; i < n; ++i) {
    s.z(i) = {normal(rng), normal(rng)};
    s.xi(i) = {normal(rng), normal(rng)};
  }
  s.error = 0.0123456789;
  s.min_distance = 0.456789;
  return s;
}

void BM_frame_text(benchmark::State& state) {
  const core::simulation_sample s = random_sample(static_cast<int>(state.range(0)));
  std::size_t bytes = 0;
  for (auto _ : state) {
    std::string f = api::stream::frame(42, s);
    bytes = f.size();
    benchmark::DoNotOptimize(f);
  }
  state.counters["bytes"] = static_cast<double>(bytes);
  state.SetItemsProcessed(state.iterations());
}

void BM_frame_nlohmann_dom(benchmark::State& state) {
  const core::simulation_sample s = random_sample(static_cast<int>(state.range(0)));
  std::size_t bytes = 0;
  for (auto _ : state) {
    const nlohmann::json f = {{"type", "frame"},
                              {"seq", 42},
                              {"t", s.t},
                              {"z", s.z},
                              {"xi", s.xi},
                              {"error", s.error},
                              {"min_distance", s.min_distance}};
    std::string text = f.dump();
    bytes = text.size();
    benchmark::DoNotOptimize(text);
  }
  state.counters["bytes"] = static_cast<double>(bytes);
  state.SetItemsProcessed(state.iterations());
}

BENCHMARK(BM_frame_text)->Arg(6)->Arg(100)->Arg(1000);
BENCHMARK(BM_frame_nlohmann_dom)->Arg(6)->Arg(100)->Arg(1000);

}  // namespace
