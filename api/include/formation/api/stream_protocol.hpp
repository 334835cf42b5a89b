#pragma once
// The JSON streaming protocol of GET /api/v1/stream, without the
// socket: client messages parsed into commands (or an api_error naming the
// field), and the server's frames and summaries encoded.
#include <optional>
#include <string>
#include <variant>

#include "formation/api/json_codec.hpp"
#include "formation/api/problem.hpp"
#include "formation/core/simulation.hpp"

namespace formation::api::stream {

// NOLINTNEXTLINE(bugprone-exception-escape): see docs/testing.md, "Static analysis"
struct start {
  json simulation;                   // the body of POST /api/v1/simulations
  std::optional<double> fps = 30.0;  // frames per wall second at most; none: "max"
  std::optional<double> speed;       // simulated seconds per wall second; none: "max"
  bool desired = false;              // frames carry z_d(t), the positions being tracked
};
struct pause {};
struct resume {};
struct stop {};
struct set_speed {
  std::optional<double> speed;  // none: "max"
};
struct retarget {
  json formation;  // a formation spec, as in POST /api/v1/formations
};

using command = std::variant<start, pause, resume, stop, set_speed, retarget>;

// Pacing bounds (docs/streaming.md): slower than min_speed a run of seconds
// would hold its stream for days; below min_fps a speed "max" run would wait
// as long between frames.
inline constexpr double min_speed = 1e-3;
inline constexpr double max_speed = 1e3;
inline constexpr double min_fps = 1.0;
inline constexpr double max_fps = 10000.0;
// "speed" of a message: a number in [min_speed, max_speed], or "max"
// (none); absent: 1. "fps": a number in [min_fps, max_fps], or "max"
// (none: no cap); absent: 30. Outside: a 422 naming the field. (A replay's
// and /foxglove's query parameters are read with them too.)
[[nodiscard]] std::optional<double> speed_of(const json& message);
[[nodiscard]] std::optional<double> fps_of(const json& message);

// One text message from the client. Malformed JSON, nesting deeper than
// max_depth (limits::max_json_depth), an unknown "type" or a bad or unknown
// field is an api_error (400 or 422) that names it.
[[nodiscard]] command parse(const std::string& message, int max_depth);

// "desired" of a message (or a replay's query): true or false; absent: false.
[[nodiscard]] bool desired_of(const json& message);

// {"type":"frame","seq":k,"segment":m,"t":…,"z":[[x,y],…],"xi":[…],
//  "error":…,"min_distance":…[,"velocity":[…]][,"desired":[…]][,"dropped":k]}
// `segment` counts retargets (emit_fn); `desired`, when given, is z_d(t).
[[nodiscard]] std::string frame(long seq, const core::simulation_sample& s, int segment = 0,
                                const core::cvector* desired = nullptr, long dropped = 0);

// A frame written after `dropped` frames were dropped for a slow reader
// says so: ,"dropped":k before its closing brace.
void stamp_dropped(std::string& frame_text, long dropped);

// {"type":"error","problem":{…}}: the problem as a JSON value (RFC 9457).
[[nodiscard]] json error_message(const api_error& problem);

}  // namespace formation::api::stream
