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
// subscription. The run's end is a status message, then the close.
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "formation/api/limits.hpp"
#include "formation/api/stream_service.hpp"
#include "stream_connection.hpp"

namespace formation::server {

struct foxglove_source {                     // what the connection shows, from the upgrade's query
  std::optional<std::string> simulation_id;  // ?simulation=<id>: replay a stored run
  std::optional<api::json> simulation;       // ?start=<body of POST /api/v1/simulations>: live
  api::stream::pacer::settings pacing;       // ?speed= (default 1), ?fps= (default 30)
  // Throws api::api_error (400 bad_request / 422 invalid_field) for a bad or
  // missing query (exactly one of simulation/start).
  static foxglove_source from_query(const std::string& query, const api::limits& bounds);
};

class foxglove_stream : public stream_connection {
 public:
  static constexpr std::string_view subprotocol = "foxglove.websocket.v1";
  foxglove_stream(beast::tcp_stream&& stream, server_state& state, foxglove_source source);

 protected:
  void open() override;
  void on_text(const std::string& text) override;
  void on_binary(const std::string& data) override;
  std::string error_text(const std::string& problem_json) override;

 private:
  struct subscription {
    std::uint32_t id = 0;
    int channel = 0;
  };
  // Changed on the strand, read by the producer at every sample.
  struct subscription_table {
    std::mutex mutex;
    std::vector<subscription> list;
    [[nodiscard]] std::vector<subscription> snapshot();
  };

  void subscribe(const api::json& request);
  void unsubscribe(const api::json& request);
  void schedule_start();
  void start_producer();
  void warn(int level, const std::string& text, const std::string& id);
  [[nodiscard]] api::stream::emit_fn emitter();
  [[nodiscard]] api::stream::done_fn finisher();

  foxglove_source source_;
  std::shared_ptr<subscription_table> subscriptions_ = std::make_shared<subscription_table>();
  bool started_ = false;  // the producer was scheduled (or failed to start)
  std::optional<boost::asio::steady_timer> start_timer_;
  static constexpr std::chrono::milliseconds subscribe_grace{100};
};

}  // namespace formation::server
