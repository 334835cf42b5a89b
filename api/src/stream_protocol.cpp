#include "formation/api/stream_protocol.hpp"

#include <cmath>

#include "formation/api/problem.hpp"

namespace formation::api::stream {
namespace {

// "speed": a positive number or "max"
std::optional<double> speed_of(const json& message) {
  const auto found = message.find("speed");
  if (found == message.end() || *found == "max") return std::nullopt;
  if (!found->is_number() || !(found->get<double>() > 0.0) ||
      !std::isfinite(found->get<double>())) {
    throw invalid_field("/speed", "speed is a positive number or \"max\"");
  }
  return found->get<double>();
}

}  // namespace

command parse(const std::string& message) {
  const json m = parse_object(message);
  const auto type = field<std::string>(m, "type");
  if (type == "start") {
    const auto found = m.find("simulation");
    if (found == m.end() || !found->is_object()) {
      throw invalid_field("/simulation",
                          "start needs \"simulation\": the body of POST /api/v1/simulations");
    }
    start s{*found, field<std::optional<double>>(m, "fps").value_or(30.0), std::nullopt};
    if (!(s.fps > 0.0 && s.fps <= 1000.0)) throw invalid_field("/fps", "fps must be in (0, 1000]");
    if (m.contains("speed")) {
      s.speed = speed_of(m);
    } else {
      s.speed = 1.0;
    }
    return s;
  }
  if (type == "pause") return pause{};
  if (type == "resume") return resume{};
  if (type == "stop") return stop{};
  if (type == "speed") {
    if (!m.contains("speed")) throw invalid_field("/speed", "\"speed\" is required");
    return set_speed{speed_of(m)};
  }
  if (type == "retarget") {
    const auto found = m.find("formation");
    if (found == m.end() || !found->is_object()) {
      throw invalid_field("/formation", "retarget needs \"formation\": a formation spec");
    }
    return retarget{*found};
  }
  throw invalid_field("/type", "unknown message type \"" + type +
                                   "\": start, pause, resume, stop, speed or retarget");
}

std::string frame(long seq, const core::simulation_sample& s, long dropped) {
  json out = {
      {"type", "frame"},
      {"seq", seq},
      {"t", s.t},
      {"z", s.z},
      {"xi", s.xi},
      {"error", s.error},
      {"min_distance", std::isfinite(s.min_distance) ? json(s.min_distance) : json(nullptr)}};
  if (s.velocity.size() > 0) out["velocity"] = s.velocity;
  if (dropped > 0) out["dropped"] = dropped;
  return out.dump();
}

}  // namespace formation::api::stream
