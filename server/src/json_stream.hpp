#pragma once
// Internal: the JSON streaming protocol (docs/streaming.md) on a WebSocket:
// GET /api/v1/stream runs the simulation of the client's start message and
// takes control messages while it runs; GET /api/v1/simulations/{id}/stream
// replays a stored run, paced by ?speed= and ?fps=.
#include <optional>
#include <string>

#include "formation/api/stream_service.hpp"
#include "stream_connection.hpp"

namespace formation::server {

class json_stream : public stream_connection {
 public:
  // A live stream, waiting for its start message.
  json_stream(beast::tcp_stream&& stream, server_state& state);
  // A replay of `replay_id`, paced as the upgrade's query says.
  json_stream(beast::tcp_stream&& stream, server_state& state, std::string replay_id,
              api::stream::pacer::settings pacing, bool desired);

 protected:
  void open() override;
  void on_text(const std::string& text) override;
  void stamp_dropped(frame& f, long dropped) override;
  std::string error_text(const std::string& problem_json) override;

 private:
  void start(const api::stream::start& request);
  void control(const api::stream::command& c);
  // Frames with z_d(t) when the client asked for "desired".
  [[nodiscard]] api::stream::emit_fn emitter(bool desired);
  [[nodiscard]] api::stream::done_fn finisher();
  std::weak_ptr<json_stream> weak_self();

  std::optional<std::string> replay_id_;
  api::stream::pacer::settings replay_pacing_;
  bool replay_desired_ = false;
  std::shared_ptr<api::stream::live_run> run_;
  int agents_ = 0;
};

}  // namespace formation::server
