#pragma once
// The Foxglove WebSocket protocol (foxglove.websocket.v1) as bytes, without
// the socket: the channels /foxglove advertises with their JSON Schemas, the
// JSON payload of a sample on each, the binary Message Data frame, and the
// status messages. server/foxglove_stream speaks it on a connection.
#include <cstdint>
#include <string>

#include "formation/api/json_codec.hpp"
#include "formation/core/formation.hpp"
#include "formation/core/simulation.hpp"

namespace formation::api::foxglove {

// Channel ids as advertised; also indexes of a sample's payloads.
enum channel : int { agents = 1, desired = 2, metrics = 3, poses = 4 };
inline constexpr int channel_count = 4;

// {"op":"advertise","channels":[…]}: the four channels, JSON encoded, each
// with its JSON Schema (foxglove.PosesInFrame's as Foxglove publishes it).
[[nodiscard]] json advertisement();

// Simulated time t ≥ 0 in nanoseconds, the clock of Message Data.
[[nodiscard]] std::uint64_t nanoseconds(double t);

// The JSON payload of sample s on a channel; `goal` gives the desired
// positions at s.t.
[[nodiscard]] std::string payload(int channel_id, const core::simulation_sample& s,
                                  const core::desired_formation& goal, std::uint64_t ns);

// Message Data: opcode 0x01, the subscription id (uint32 LE), the timestamp
// (uint64 LE), the payload.
[[nodiscard]] std::string message_data(std::uint32_t subscription, std::uint64_t ns,
                                       const std::string& body);

// {"op":"status","level":…,"message":…,"id":…}; level 0 info, 1 warning, 2 error.
[[nodiscard]] std::string status_json(int level, const std::string& message, const std::string& id);
// "Invalid field: … (/subscriptions/0/channelId)": a problem in one line.
[[nodiscard]] std::string problem_message(const json& problem);
// A stream's last message ({"type":"summary"|"error",…}) as a status.
[[nodiscard]] std::string ending_status(const json& last_message);

}  // namespace formation::api::foxglove
