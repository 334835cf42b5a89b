#include "json_stream.hpp"

#include <atomic>
#include <boost/asio/post.hpp>

namespace formation::server {

json_stream::json_stream(connection_stream&& stream, server_state& state)
    : stream_connection(std::move(stream), state), session_(state.service, std::nullopt) {}

json_stream::json_stream(connection_stream&& stream, server_state& state,
                         api::stream::replay_upgrade replay)
    : stream_connection(std::move(stream), state),
      session_(state.service, std::move(replay.simulation_id)),
      replay_pacing_(replay.pacing),
      replay_desired_(replay.desired) {}

std::weak_ptr<json_stream> json_stream::weak_self() {
  return std::static_pointer_cast<json_stream>(shared_from_this());
}

std::string json_stream::error_text(const api::api_error& problem) {
  return api::stream::error_message(problem).dump();
}

void json_stream::open() {
  if (!session_.is_replay()) return expect_start("start message");  // a live stream waits for it
  auto clock = producing(replay_pacing_);  // before the producer starts: it reads pacer_
  session_.producing(clock);
  auto self = std::static_pointer_cast<json_stream>(shared_from_this());
  off_strand([self, clock, emit = emitter(replay_desired_), done = finisher()]() mutable {
    try {
      api::stream::start_replay(self->state_.service, *self->session_.replay_id(), clock,
                                std::move(emit), std::move(done));
    } catch (const std::exception&) {
      self->on_strand([self, problem = api::current_problem()] {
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
  return [to](const api::stream::ending& e) {
    const auto self = to.lock();
    if (!self) return;
    const websocket::close_code code = close_code_of(e);
    self->on_strand([self, text = e.message.dump(), code]() mutable {
      self->send_last({std::move(text)}, code);
    });
  };
}

void json_stream::on_text(const std::string& text) {
  using session = api::stream::json_session;
  session::decision d = session_.on_text(text);
  if (auto* a = std::get_if<session::answer>(&d)) return send_now({a->message.dump()});
  if (auto* e = std::get_if<session::end>(&d)) {
    return fail(e->problem, websocket::close_code::policy_error);
  }
  if (auto* b = std::get_if<session::begin>(&d)) return start(b->request);
}

// The setup (transform, stabilizer, the stored document) is computed on the
// worker pool, as an HTTP request's would be, not on the socket thread that
// every other stream's frames go through.
void json_stream::start(const api::stream::start& request) {
  auto clock = producing({request.speed, request.fps});  // before the producer starts
  session_.producing(clock);
  auto self = std::static_pointer_cast<json_stream>(shared_from_this());
  off_strand([self, request, clock, emit = emitter(request.desired), done = finisher()]() mutable {
    try {
      // Posted before the run starts: on the strand before its first frame.
      const auto ready = [self](std::shared_ptr<api::stream::live_run> run, int agents) {
        self->on_strand([self, run = std::move(run), agents]() mutable {
          self->session_.started(std::move(run), agents);
        });
      };
      (void)api::stream::start_live(self->state_.service, request, clock, std::move(emit),
                                    std::move(done), ready);
    } catch (const std::exception&) {
      self->on_strand([self, problem = api::current_problem()] {
        self->fail(problem, websocket::close_code::policy_error);
      });
    }
  });
}

void json_stream::stamp_dropped(frame& f, long dropped) {
  api::stream::stamp_dropped(f.front().data, dropped);
}

}  // namespace formation::server
