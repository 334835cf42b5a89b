#include "formation/api/stream_run.hpp"

#include <cmath>
#include <limits>
#include <utility>

#include "formation/api/formation_json.hpp"
#include "formation/api/store.hpp"
#include "formation/api/trajectory_store.hpp"

namespace formation::api::stream {
namespace {

// The sample at the end of a run is never skipped by the fps cap.
bool is_last(double t, double end) { return t >= end - 1e-9 * std::max(1.0, std::abs(end)); }

}  // namespace

live_run::live_run(simulation_setup setup, pacer& clock)
    : setup_(std::move(setup)), clock_(clock) {}

void live_run::retarget(core::desired_formation next, json spec) {
  {
    const std::lock_guard lock(mutex_);
    pending_.emplace(std::move(next), std::move(spec));
  }
  clock_.interrupt();
}

live_run::outcome live_run::run(const emit_fn& emit, const std::function<bool(double)>& keep_going,
                                compute_budget* budget, const core::interrupt& stop,
                                const std::function<void(const core::simulation_sample&)>& sink) {
  core::formation_dynamics dynamics = setup_.dynamics;
  core::initial_condition initial = setup_.initial;
  core::simulation_options options = setup_.options;
  options.stop = stop;
  // The pacer's verdict, its waiting not counted as computing time.
  const auto paced = [&](double t, bool last) {
    if (!budget) return clock_.next(t, last);
    const auto begin = compute_budget::clock::now();
    const pacer::verdict v = clock_.next(t, last);
    budget->exclude(compute_budget::clock::now() - begin);
    return v;
  };
  const double begin = options.start_time;
  const double end = begin + options.duration;
  const auto progress = [&](double t) { return (t - begin) / setup_.options.duration; };
  json spec = setup_.description.value("formation", json(nullptr));
  outcome out;
  // The sink sees what the outcome keeps: not a later segment's first
  // sample, which repeats the state the previous one ended in.
  bool skip_first = false;
  if (sink) {
    options.sample_sink = [&sink, &skip_first](const core::simulation_sample& s) {
      if (std::exchange(skip_first, false)) return;
      sink(s);
    };
  }
  for (int number = 0;; ++number) {  // one segment per formation
    const bool continuing = !out.result.samples.empty();
    skip_first = continuing;
    core::simulation_result segment = core::simulate(
        dynamics, initial, options,
        [&](const core::simulation_sample& s) {
          if (!keep_going(progress(s.t))) return false;
          switch (paced(s.t, is_last(s.t, end))) {
            case pacer::verdict::send:
              emit(s, dynamics.desired(), number);
              return true;
            case pacer::verdict::skip:
              return true;
            case pacer::verdict::stopped:
            case pacer::verdict::interrupted:
              return false;
          }
          return false;
        },
        [&](double t, long) { return keep_going(progress(t)) && !clock_.stopped(); });
    out.segments.push_back({{"start_time", options.start_time},
                            {"formation", spec},
                            {"summary", summary_json(segment.summary)}});
    out.result.summary = std::move(segment.summary);
    // Kept for the store, moved rather than copied (a long run at n = 100
    // holds hundreds of MB). A later segment's first sample repeats the state
    // the previous one ended in, measured against the new formation: the
    // store keeps the earlier one.
    auto first = segment.samples.begin() + (continuing ? 1 : 0);
    out.result.samples.insert(out.result.samples.end(), std::make_move_iterator(first),
                              std::make_move_iterator(segment.samples.end()));
    segment.samples.clear();
    std::optional<std::pair<core::desired_formation, json>> next;
    {
      const std::lock_guard lock(mutex_);
      next.swap(pending_);
    }
    const core::simulation_sample& last = out.result.samples.back();
    if (!next || clock_.stopped() || is_last(last.t, end) ||
        out.result.summary.stop != core::stop_reason::callback) {
      break;
    }
    initial = {last.z,
               dynamics.is_double() ? std::optional<core::cvector>(last.velocity) : std::nullopt};
    options.start_time = last.t;
    options.duration = end - last.t;
    options.max_samples =
        std::max<long>(1, options.max_samples - static_cast<long>(out.result.samples.size()));
    options.max_steps = std::max<long>(
        1, options.max_steps - out.result.summary.steps - out.result.summary.rejected_steps);
    dynamics = core::formation_dynamics(dynamics.phi(), dynamics.d(), std::move(next->first),
                                        dynamics.radii(), dynamics.d2(), dynamics.pairing());
    spec = std::move(next->second);
  }
  return out;
}

std::optional<stored_run> load_stored_run(store& db, const std::string& id) {
  std::optional<json> doc = db.get("simulations", id);
  // A run's chunks are written before its document says it finished.
  if (!doc || doc->value("status", std::string()) == "running") return std::nullopt;
  if (!db.trajectory_chunk_at(id, 0)) return std::nullopt;
  return stored_run{id, std::move(*doc), &db};
}

formation_schedule::formation_schedule(const json& document, const limits& bounds) {
  const json& request = document.at("request");
  by_start_.push_back({-std::numeric_limits<double>::infinity(), 0,
                       formation_from_spec(request.at("formation"), bounds, "/formation")});
  // A streamed run records its segments, the first one's formation being
  // the request's (null when the request's was given by id).
  const json segments = document.value("segments", json::array());
  for (std::size_t k = 0; k < segments.size(); ++k) {
    const json& s = segments[k];
    const int number = static_cast<int>(k);
    by_start_.push_back({s.at("start_time").get<double>(), number,
                         s.at("formation").is_null()
                             ? by_start_.back().formation
                             : formation_from_spec(s.at("formation"), bounds, "/formation")});
  }
}

const formation_schedule::in_force& formation_schedule::entry_at(double t) const {
  // The sample at a switch time belongs to the segment that ended there:
  // the store keeps it, measured against that formation.
  const in_force* found = &by_start_.front();
  for (const in_force& e : by_start_) {
    if (e.start < t) found = &e;
  }
  return *found;
}

int formation_schedule::segment_at(double t) const { return entry_at(t).segment; }

const core::desired_formation& formation_schedule::at(double t) const {
  return entry_at(t).formation;
}

bool replay(const stored_run& run, const limits& bounds, pacer& clock, const emit_fn& emit) {
  const formation_schedule goals(run.document, bounds);
  // Each sample goes out once the next one is read, so that the last one is
  // known to be last (the fps cap never skips it).
  std::optional<core::simulation_sample> held;
  const auto pass = [&](bool last) {
    switch (clock.next(held->t, last)) {
      case pacer::verdict::send:
        emit(*held, goals.at(held->t), goals.segment_at(held->t));
        return true;
      case pacer::verdict::skip:
      case pacer::verdict::interrupted:
        return true;
      case pacer::verdict::stopped:
        return false;
    }
    return false;
  };
  bool stopped = false;
  for_each_chunk(*run.db, run.id, [&](const std::vector<core::simulation_sample>& samples) {
    for (const core::simulation_sample& s : samples) {
      if (held && !pass(false)) {
        stopped = true;
        return false;
      }
      held = s;
    }
    return true;
  });
  if (stopped) return false;
  return !held || pass(true);
}

}  // namespace formation::api::stream
