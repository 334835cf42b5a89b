#pragma once
// What a WebSocket upgrade opens, decided from its request line alone (path
// and query) before the transport hands the socket over: the JSON protocol's
// live stream or replay, or the Foxglove protocol (docs/streaming.md). The
// route table (router::add_upgrade) maps each upgrade path to one of these.
#include <optional>
#include <string>
#include <variant>

#include "formation/api/json_codec.hpp"
#include "formation/api/limits.hpp"
#include "formation/api/stream_pacer.hpp"

namespace formation::api::stream {

// GET /api/v1/stream: the connection waits for its start message.
struct live_upgrade {};

// GET /api/v1/simulations/{id}/stream?speed=&fps=&desired=: a replay.
struct replay_upgrade {
  std::string simulation_id;
  pacer::settings pacing;
  bool desired = false;  // frames carry z_d(t)
};

// GET /foxglove: ?simulation=<id> replays a stored run, ?start=<the
// URL-encoded body of POST /api/v1/simulations> runs one live.
struct foxglove_upgrade {
  std::optional<std::string> simulation_id;
  std::optional<json> simulation;
  pacer::settings pacing;
};

using upgrade = std::variant<live_upgrade, replay_upgrade, foxglove_upgrade>;

// The WebSocket protocols, as the route table names them.
inline constexpr const char* json_protocol = "formation.stream.v1";
inline constexpr const char* foxglove_protocol = "foxglove.websocket.v1";

// The pacing parameters of an upgrade's query, read as a start message's
// fields would be (speed_of, fps_of, desired_of): a value is "max" or a
// decimal number with nothing after it, within the message's bounds.
// Anything else is a 400 api_error naming the parameter.
[[nodiscard]] pacer::settings pacing_of_query(const std::string& query);
[[nodiscard]] bool desired_of_query(const std::string& query);

// Throws a 400 api_error for a query that does not name exactly one run, a
// 413 when ?start= is longer than bounds.max_body_bytes (it arrives with
// the header, so the body limit does not see it), and the start message's
// 400 for a ?start= that is not a JSON object.
[[nodiscard]] foxglove_upgrade foxglove_of_query(const std::string& query, const limits& bounds);

}  // namespace formation::api::stream
