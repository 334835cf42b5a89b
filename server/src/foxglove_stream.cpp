#include "foxglove_stream.hpp"

#include <chrono>

#include "formation/api/foxglove_protocol.hpp"
#include "formation/api/problem.hpp"

namespace formation::server {
namespace {

using api::json;

// The same for every connection of this process, so that a client can tell
// a reconnection from a restarted server.
const std::string& session_id() {
  static const std::string id =
      std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(
                         std::chrono::system_clock::now().time_since_epoch())
                         .count());
  return id;
}

}  // namespace

foxglove_stream::foxglove_stream(connection_stream&& stream, server_state& state,
                                 api::stream::foxglove_upgrade source)
    : stream_connection(std::move(stream), state), source_(std::move(source)) {}

std::string foxglove_stream::error_text(const api::api_error& problem) {
  return api::foxglove::error_status(problem);
}

void foxglove_stream::open() {
  send_now({api::foxglove::server_info(source_, session_id()).dump()});
  send_now({api::foxglove::advertisement().dump()});
  expect_start("subscribe");  // what starts the run
}

void foxglove_stream::on_text(const std::string& text) {
  api::foxglove::subscription_table::outcome out =
      subscriptions_->on_text(text, state_.service.bounds().max_json_depth);
  for (std::string& reply : out.replies) send_now({std::move(reply)});
  if (out.added && !started_) schedule_start();
}

// Clients send no binary messages to a server without clientPublish or
// services; an error, but the stream goes on.
void foxglove_stream::on_binary(const std::string&) {
  send_now({error_text(
      api::bad_request("this server takes no binary messages (no clientPublish, no services)"))});
}

// Shortly after the first subscription: a client subscribes channel by
// channel, and every channel should see the run from its start.
void foxglove_stream::schedule_start() {
  started_ = true;
  clear_start_deadline();
  start_timer_.emplace(executor());
  start_timer_->expires_after(subscribe_grace);
  auto self = std::static_pointer_cast<foxglove_stream>(shared_from_this());
  start_timer_->async_wait([self](beast::error_code ec) {
    if (!ec && !self->closing()) self->start_producer();
  });
}

void foxglove_stream::start_producer() {
  // Before the producer starts: its thread reads pacer_ in hand().
  auto clock = producing(source_.pacing);
  auto self = std::static_pointer_cast<foxglove_stream>(shared_from_this());
  off_strand([self, clock, emit = emitter(), done = finisher()]() mutable {
    try {
      const api::stream::foxglove_upgrade& source = self->source_;
      if (source.simulation_id) {
        api::stream::start_replay(self->state_.service, *source.simulation_id, clock,
                                  std::move(emit), std::move(done));
        return;
      }
      const api::stream::live_stream live = api::stream::start_live(
          self->state_.service,
          api::stream::start{*source.simulation, source.pacing.fps, source.pacing.speed}, clock,
          std::move(emit), std::move(done));
      self->on_strand([self, id = live.simulation_id, n = live.agents] {
        self->send_now({api::foxglove::status_json(
            0, "simulation " + id + " started with " + std::to_string(n) + " agents", "started")});
      });
    } catch (const std::exception&) {
      const api::api_error problem = api::current_problem();
      self->on_strand([self, problem] {
        self->fail(problem, problem.status() >= 500 ? websocket::close_code::internal_error
                                                    : websocket::close_code::policy_error);
      });
    }
  });
}

// One frame per sample: a Message Data for each subscription at that moment.
api::stream::emit_fn foxglove_stream::emitter() {
  std::weak_ptr<stream_connection> to = shared_from_this();
  return [to, table = subscriptions_](const core::simulation_sample& s,
                                      const core::desired_formation& goal, int) {
    std::vector<std::string> messages = table->sample_messages(s, goal);
    if (messages.empty()) return;  // all unsubscribed: a frame needs a message
    frame f;
    f.reserve(messages.size());
    for (std::string& m : messages) f.push_back({std::move(m), true});
    hand(to, std::move(f));
  };
}

// The producer's last message, on the strand: the summary closes normally,
// an error with 1008 (the request) or 1011 (the server).
api::stream::done_fn foxglove_stream::finisher() {
  std::weak_ptr<foxglove_stream> to = std::static_pointer_cast<foxglove_stream>(shared_from_this());
  return [to](const api::stream::ending& e) {
    const auto self = to.lock();
    if (!self) return;
    const websocket::close_code code = close_code_of(e);
    self->on_strand([self, text = api::foxglove::ending_status(e.message), code]() mutable {
      self->send_last({std::move(text)}, code);
    });
  };
}

}  // namespace formation::server
