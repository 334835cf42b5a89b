#pragma once
// The Foxglove WebSocket protocol of one /foxglove connection, without the
// socket: its serverInfo, the client's subscribe and unsubscribe messages
// applied to its subscription table, and a sample as the Message Data of
// every subscription. server/foxglove_stream moves the bytes.
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "formation/api/foxglove_protocol.hpp"
#include "formation/api/problem.hpp"
#include "formation/api/stream_upgrade.hpp"

namespace formation::api::foxglove {

// {"op":"serverInfo",…}: what the connection shows (replay or live, its
// pacing) in its metadata. `session_id` tells a reconnection from a restart.
[[nodiscard]] json server_info(const stream::foxglove_upgrade& source,
                               const std::string& session_id);

// A problem as an error status (level 2) naming its type.
[[nodiscard]] std::string error_status(const api_error& problem);

// The subscriptions of one connection: changed by its messages, read by the
// producer at every sample. Thread-safe.
class subscription_table {
 public:
  struct subscription {
    std::uint32_t id = 0;
    int channel = 0;
  };
  struct outcome {
    std::vector<std::string> replies;  // status messages to send, in order
    bool added = false;                // a subscription was added
  };

  // A text message from the client. Every error is a status reply and the
  // stream goes on; in a subscribe, each entry stands alone (a bad one is
  // reported, the others are taken).
  [[nodiscard]] outcome on_text(const std::string& text, int max_depth);

  [[nodiscard]] std::vector<subscription> snapshot() const;

  // One Message Data per subscription, each channel's payload encoded once;
  // empty when nothing is subscribed.
  [[nodiscard]] std::vector<std::string> sample_messages(const core::simulation_sample& s,
                                                         const core::desired_formation& goal) const;

 private:
  void subscribe(const json& request, outcome& out);
  void unsubscribe(const json& request, outcome& out);
  void add(const json& entry, const std::string& at);

  mutable std::mutex mutex_;
  std::vector<subscription> list_;
};

}  // namespace formation::api::foxglove
