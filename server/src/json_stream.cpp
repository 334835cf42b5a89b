#include "json_stream.hpp"

#include <atomic>
#include <boost/asio/post.hpp>

#include "formation/api/formation_json.hpp"
#include "formation/api/problem.hpp"

namespace formation::server {
namespace {

std::string problem_json(const api::api_error& e) { return api::problem_response(e).body; }

}  // namespace

json_stream::json_stream(beast::tcp_stream&& stream, server_state& state)
    : stream_connection(std::move(stream), state) {}

json_stream::json_stream(beast::tcp_stream&& stream, server_state& state, std::string replay_id,
                         api::stream::pacer::settings pacing, bool desired)
    : stream_connection(std::move(stream), state),
      replay_id_(std::move(replay_id)),
      replay_pacing_(pacing),
      replay_desired_(desired) {}

std::weak_ptr<json_stream> json_stream::weak_self() {
  return std::static_pointer_cast<json_stream>(shared_from_this());
}

std::string json_stream::error_text(const std::string& problem) {
  return api::json{{"type", "error"}, {"problem", api::json::parse(problem)}}.dump();
}

void json_stream::open() {
  if (!replay_id_) return expect_start("start message");  // a live stream waits for it
  auto clock = producing(replay_pacing_);  // before the producer starts: it reads pacer_
  auto self = std::static_pointer_cast<json_stream>(shared_from_this());
  off_strand([self, clock, emit = emitter(replay_desired_), done = finisher()]() mutable {
    try {
      api::stream::start_replay(self->state_.service, *self->replay_id_, clock, std::move(emit),
                                std::move(done));
    } catch (const std::exception&) {
      self->on_strand([self, problem = problem_json(api::current_problem())] {
        self->fail(problem, websocket::close_code::policy_error);
      });
    }
  });
}

// Frames are numbered as they are made: a gap in seq is frames dropped.
api::stream::emit_fn json_stream::emitter(bool desired) {
  auto seq = std::make_shared<std::atomic<long>>(0);
  std::weak_ptr<stream_connection> to = shared_from_this();
  return [to, seq, desired](const core::simulation_sample& s, const core::desired_formation& goal,
                            int segment) {
    if (!desired) return hand(to, {{api::stream::frame((*seq)++, s, segment)}});
    const core::cvector positions = goal.desired(s.t).position;
    hand(to, {{api::stream::frame((*seq)++, s, segment, &positions)}});
  };
}

// The producer's last message, on the strand: the summary closes normally,
// an error with 1008 (the request) or 1011 (the server).
api::stream::done_fn json_stream::finisher() {
  std::weak_ptr<json_stream> to = weak_self();
  return [to](api::stream::ending e) {
    const auto self = to.lock();
    if (!self) return;
    const websocket::close_code code = close_code_of(e);
    self->on_strand([self, text = e.message.dump(), code]() mutable {
      self->send_last({std::move(text)}, code);
    });
  };
}

void json_stream::on_text(const std::string& text) {
  api::stream::command c;
  try {
    c = api::stream::parse(text, state_.service.bounds().max_json_depth);
  } catch (const std::exception&) {
    const std::string problem = problem_json(api::current_problem());
    // Before the stream has started there is nothing to keep going.
    if (!pacer_) return fail(problem, websocket::close_code::policy_error);
    return send_now({error_text(problem)});
  }
  if (const auto* s = std::get_if<api::stream::start>(&c)) {
    if (pacer_ || replay_id_) {
      return send_now({error_text(problem_json(api::bad_request(
          replay_id_ ? "a replay starts by itself: no start message"
                     : "the stream has already started")))});
    }
    return start(*s);
  }
  if (!pacer_) {
    return fail(problem_json(api::bad_request("the first message must be start")),
                websocket::close_code::policy_error);
  }
  try {
    control(c);
  } catch (const std::exception&) {
    send_now({error_text(problem_json(api::current_problem()))});
  }
}

// The setup (transform, stabilizer, the stored document) is computed on the
// worker pool, as an HTTP request's would be, not on the socket thread that
// every other stream's frames go through.
void json_stream::start(const api::stream::start& request) {
  auto clock = producing({request.speed, request.fps});  // before the producer starts
  auto self = std::static_pointer_cast<json_stream>(shared_from_this());
  off_strand([self, request, clock, emit = emitter(request.desired),
              done = finisher()]() mutable {
    try {
      api::stream::live_stream live = api::stream::start_live(
          self->state_.service, request, clock, std::move(emit), std::move(done));
      self->on_strand([self, live = std::move(live)] {
        self->run_ = live.run;
        self->agents_ = live.agents;
      });
    } catch (const std::exception&) {
      self->on_strand([self, problem = problem_json(api::current_problem())] {
        self->fail(problem, websocket::close_code::policy_error);
      });
    }
  });
}

void json_stream::control(const api::stream::command& c) {
  if (std::holds_alternative<api::stream::stop>(c)) return pacer_->stop();
  if (std::holds_alternative<api::stream::pause>(c)) return pacer_->pause();
  if (std::holds_alternative<api::stream::resume>(c)) return pacer_->resume();
  if (const auto* s = std::get_if<api::stream::set_speed>(&c)) return pacer_->set_speed(s->speed);
  if (const auto* r = std::get_if<api::stream::retarget>(&c)) {
    if (replay_id_) throw api::bad_request("a replay cannot be retargeted");
    if (!run_) throw api::bad_request("the run is still starting: retarget it once frames come");
    core::desired_formation next =
        api::formation_from_spec(r->formation, state_.service.bounds(), "/formation");
    if (next.size() != agents_) {
      throw api::invalid_field("/formation", "the new formation has " +
                                                 std::to_string(next.size()) +
                                                 " points, the stream " +
                                                 std::to_string(agents_) + " agents");
    }
    run_->retarget(std::move(next), r->formation);
  }
}

void json_stream::stamp_dropped(frame& f, long dropped) {
  std::string& text = f.front().data;  // {…}: the count goes before the last brace
  text.pop_back();
  text += ",\"dropped\":" + std::to_string(dropped) + "}";
}

}  // namespace formation::server
