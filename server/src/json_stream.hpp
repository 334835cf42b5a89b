#pragma once
// Internal: the JSON streaming protocol (docs/streaming.md) on a WebSocket:
// GET /api/v1/stream runs the simulation of the client's start message and
// takes control messages while it runs; GET /api/v1/simulations/{id}/stream
// replays a stored run, paced by ?speed= and ?fps=. What a message means is
// api::stream::json_session's to decide; this class moves its bytes.
#include <optional>
#include <string>

#include "formation/api/stream_service.hpp"
#include "formation/api/stream_session.hpp"
#include "formation/api/stream_upgrade.hpp"
#include "stream_connection.hpp"

namespace formation::server {

class json_stream : public stream_connection {
 public:
  // A live stream, waiting for its start message.
  json_stream(connection_stream&& stream, server_state& state);
  // A replay, paced as the upgrade's query says.
  json_stream(connection_stream&& stream, server_state& state, api::stream::replay_upgrade replay);

 protected:
  void open() override;
  void on_text(const std::string& text) override;
  void stamp_dropped(frame& f, long dropped) override;
  std::string error_text(const api::api_error& problem) override;

 private:
  void start(const api::stream::start& request);
  // Frames with z_d(t) when the client asked for "desired".
  [[nodiscard]] api::stream::emit_fn emitter(bool desired);
  [[nodiscard]] api::stream::done_fn finisher();
  std::weak_ptr<json_stream> weak_self();

  api::stream::json_session session_;
  api::stream::pacer::settings replay_pacing_;
  bool replay_desired_ = false;
};

}  // namespace formation::server
