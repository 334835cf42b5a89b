#include "formation/api/admission.hpp"

#include <string>

#include "formation/api/problem.hpp"

namespace formation::api {
namespace {

bool try_increment(std::atomic<int>& counter, int max) {
  int running = counter.load();
  while (running < max) {
    if (counter.compare_exchange_weak(running, running + 1)) return true;
  }
  return false;
}

api_error busy(const std::string& detail) {
  api_error out(503, "busy", "Service Unavailable", detail);
  out.headers.emplace_back("Retry-After", "1");
  return out;
}

}  // namespace

bool admission::try_start_simulation(int max) { return try_increment(simulations_, max); }

bool admission::try_start_live_run(int max) { return try_increment(live_runs_, max); }

bool admission::try_open_stream(int max) { return try_increment(streams_, max); }

bool admission::try_hold_sample_agents(long count, long max) {
  long held = held_sample_agents_.load();
  do {
    if (held + count > max) return false;
  } while (!held_sample_agents_.compare_exchange_weak(held, held + count));
  return true;
}

simulation_slot::simulation_slot(admission& a, int max, run_kind kind, long sample_agents,
                                 long max_held)
    : admission_(a), kind_(kind) {
  const bool live = kind == run_kind::live;
  if (!(live ? a.try_start_live_run(max) : a.try_start_simulation(max))) {
    throw busy("the server is running its limit of " + std::to_string(max) +
               (live ? " live streamed simulations" : " simulations") + " at once; retry shortly");
  }
  if (sample_agents > 0 && !a.try_hold_sample_agents(sample_agents, max_held)) {
    live ? a.finish_live_run() : a.finish_simulation();
    throw busy("the simulations running hold " + std::to_string(a.sample_agents_held()) +
               " sample-agents; this one's " + std::to_string(sample_agents) +
               " more would pass the limit of " + std::to_string(max_held) +
               " (--max-held-sample-agents); retry shortly");
  }
  sample_agents_ = sample_agents;
}

simulation_slot::~simulation_slot() {
  if (sample_agents_ > 0) admission_.release_sample_agents(sample_agents_);
  if (kind_ == run_kind::live) {
    admission_.finish_live_run();
  } else {
    admission_.finish_simulation();
  }
}

}  // namespace formation::api
