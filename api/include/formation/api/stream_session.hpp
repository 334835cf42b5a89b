#pragma once
// The JSON streaming protocol of one connection (docs/streaming.md), without
// the socket: what each client message means in the stream's phase, and the
// control messages applied to the run. The transport calls it on the
// connection's strand, one call at a time, and does what the decision says.
//
// A live stream waits for its start message; anything else first is an
// error that ends the stream. Once started, bad messages are answered with
// an error message and the stream goes on. A replay starts by itself and
// takes the control messages but start and retarget.
#include <memory>
#include <optional>
#include <string>
#include <variant>

#include "formation/api/problem.hpp"
#include "formation/api/service.hpp"
#include "formation/api/stream_pacer.hpp"
#include "formation/api/stream_protocol.hpp"
#include "formation/api/stream_service.hpp"

namespace formation::api::stream {

class json_session {
 public:
  // A live stream (no replay id) or a replay of a stored run.
  json_session(service& s, std::optional<std::string> replay_id);

  struct handled {};  // a control message, applied
  struct answer {     // send this error message; the stream goes on
    json message;
  };
  struct end {  // send this problem as the last message, close 1008
    api_error problem;
  };
  struct begin {  // start the run of this message (producing(), then start_live)
    start request;
  };
  using decision = std::variant<handled, answer, end, begin>;

  [[nodiscard]] decision on_text(const std::string& text);

  // The run is being produced, paced by `clock` (from the start message, or
  // the replay's query); then, for a live run, the run start_live made
  // (its ready_fn) and its number of agents.
  void producing(std::shared_ptr<pacer> clock);
  void started(std::shared_ptr<live_run> run, int agents);

  [[nodiscard]] bool is_replay() const noexcept { return replay_id_.has_value(); }
  [[nodiscard]] const std::optional<std::string>& replay_id() const noexcept { return replay_id_; }

 private:
  // Throws an api_error for a control the stream cannot take now.
  void control(const command& c);
  void retarget_run(const retarget& r);

  service& service_;
  std::optional<std::string> replay_id_;
  std::shared_ptr<pacer> pacer_;
  std::shared_ptr<live_run> run_;
  int agents_ = 0;
};

}  // namespace formation::api::stream
