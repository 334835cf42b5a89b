#include "formation/api/stream_session.hpp"

#include "formation/api/formation_json.hpp"

namespace formation::api::stream {

json_session::json_session(service& s, std::optional<std::string> replay_id)
    : service_(s), replay_id_(std::move(replay_id)) {}

void json_session::producing(std::shared_ptr<pacer> clock) { pacer_ = std::move(clock); }

void json_session::started(std::shared_ptr<live_run> run, int agents) {
  run_ = std::move(run);
  agents_ = agents;
}

json_session::decision json_session::on_text(const std::string& text) {
  command c;
  try {
    c = parse(text, service_.bounds().max_json_depth);
  } catch (const std::exception&) {
    // Before the stream has started there is nothing to keep going.
    if (!pacer_) return end{current_problem()};
    return answer{error_message(current_problem())};
  }
  if (auto* s = std::get_if<start>(&c)) {
    if (pacer_ || replay_id_) {
      return answer{
          error_message(bad_request(replay_id_ ? "a replay starts by itself: no start message"
                                               : "the stream has already started"))};
    }
    return begin{std::move(*s)};
  }
  if (!pacer_) return end{bad_request("the first message must be start")};
  try {
    control(c);
  } catch (const std::exception&) {
    return answer{error_message(current_problem())};
  }
  return handled{};
}

void json_session::control(const command& c) {
  if (std::holds_alternative<stop>(c)) return pacer_->stop();
  if (std::holds_alternative<pause>(c)) return pacer_->pause();
  if (std::holds_alternative<resume>(c)) return pacer_->resume();
  if (const auto* s = std::get_if<set_speed>(&c)) return pacer_->set_speed(s->speed);
  if (const auto* r = std::get_if<retarget>(&c)) return retarget_run(*r);
}

// The new formation must have the stream's n; the run tracks it from the
// state it has reached.
void json_session::retarget_run(const retarget& r) {
  if (replay_id_) throw bad_request("a replay cannot be retargeted");
  if (!run_) throw bad_request("the run is still starting: retarget it once frames come");
  core::desired_formation next = formation_from_spec(r.formation, service_.bounds(), "/formation");
  if (next.size() != agents_) {
    throw invalid_field("/formation", "the new formation has " + std::to_string(next.size()) +
                                          " points, the stream " + std::to_string(agents_) +
                                          " agents");
  }
  run_->retarget(std::move(next), r.formation);
}

}  // namespace formation::api::stream
