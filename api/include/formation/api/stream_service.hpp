#pragma once
// Streams as the service runs them, without the socket: a live
// stream is a simulation like a POSTed one (stored, visible at
// GET /api/v1/simulations/{id} while it runs, cancelled by DELETE or at
// shutdown); a replay streams a stored one. Both run on a thread of the
// service's job registry and end by calling `done` exactly once with the
// last message of the stream: {"type":"summary",…} or {"type":"error",…}.
#include <functional>
#include <memory>
#include <string>

#include "formation/api/service.hpp"
#include "formation/api/stream_protocol.hpp"
#include "formation/api/stream_run.hpp"

namespace formation::api::stream {

struct ending {
  json message;                 // {"type":"summary",…} or {"type":"error","problem":…}
  bool internal_error = false;  // the stream failed on the server's side (close 1011)
};
using done_fn = std::function<void(ending)>;

// Starts the simulation of a start message. Bad input throws an api_error
// before anything is stored or started. The run is paced by `clock`.
struct live_stream {
  std::string simulation_id;
  std::shared_ptr<live_run> run;  // for retarget
  int agents = 0;
};
// `ready` is called with the run and its n before the run starts, so that
// a transport that posts it to the connection's strand has it there before
// any frame (a retarget may follow the first frame).
using ready_fn = std::function<void(std::shared_ptr<live_run> run, int agents)>;
[[nodiscard]] live_stream start_live(service& s, const start& message,
                                     const std::shared_ptr<pacer>& clock, emit_fn emit,
                                     done_fn done, const ready_fn& ready = {});

// What start_live would refuse of `simulation` (the body of
// POST /api/v1/simulations) before it starts: throws that api_error, else
// returns, having stored and started nothing. It builds the setup to know
// (a stabilizer the server computes is computed, admitted as start_live
// admits it) and drops it, so that a connection waiting to start holds no
// setup; start_live builds it again.
void check_live(service& s, const json& simulation);

// Starts replaying stored simulation `id` (404 api_error if it has no
// trajectory).
void start_replay(service& s, const std::string& id, const std::shared_ptr<pacer>& clock,
                  emit_fn emit, done_fn done);

}  // namespace formation::api::stream
