#pragma once
// Internal: the Foxglove WebSocket protocol (foxglove.websocket.v1) at
// GET /foxglove, so that Foxglove (or any client of the protocol) can show a
// run: ?simulation=<id> replays a stored one, ?start=<URL-encoded body of
// POST /api/v1/simulations> runs one live; ?speed= and ?fps= pace both.
//
// On open the server sends serverInfo and advertises four JSON channels
// (agents, desired formation, metrics, and foxglove.PosesInFrame for the 3D
// panel). The run starts at the first subscribe, so that no sample is lost;
// each paced sample becomes one frame holding a Message Data per
// subscription. The run's end is a status message, then the close. What the
// messages mean is api::foxglove's (foxglove_session.hpp); this class moves
// the bytes and starts the run.
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "formation/api/foxglove_session.hpp"
#include "formation/api/stream_service.hpp"
#include "formation/api/stream_upgrade.hpp"
#include "stream_connection.hpp"

namespace formation::server {

class foxglove_stream : public stream_connection {
 public:
  static constexpr std::string_view subprotocol = api::stream::foxglove_protocol;
  foxglove_stream(connection_stream&& stream, server_state& state,
                  api::stream::foxglove_upgrade source);

 protected:
  void open() override;
  void on_text(const std::string& text) override;
  void on_binary(const std::string& data) override;
  std::string error_text(const api::api_error& problem) override;

 private:
  void schedule_start();
  void start_producer();
  [[nodiscard]] api::stream::emit_fn emitter();
  [[nodiscard]] api::stream::done_fn finisher();

  api::stream::foxglove_upgrade source_;
  // Changed on the strand, read by the producer at every sample.
  std::shared_ptr<api::foxglove::subscription_table> subscriptions_ =
      std::make_shared<api::foxglove::subscription_table>();
  bool started_ = false;  // the producer was scheduled (or failed to start)
  std::optional<boost::asio::steady_timer> start_timer_;
  static constexpr std::chrono::milliseconds subscribe_grace{100};
};

}  // namespace formation::server
