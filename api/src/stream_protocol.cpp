#include "formation/api/stream_protocol.hpp"

#include <cmath>

#include "formation/api/problem.hpp"

namespace formation::api::stream {

std::optional<double> speed_of(const json& message) {
  const auto found = message.find("speed");
  if (found == message.end()) return 1.0;
  if (*found == "max") return std::nullopt;
  if (!found->is_number() || !(found->get<double>() > 0.0) ||
      !std::isfinite(found->get<double>())) {
    throw invalid_field("/speed", "speed is a positive number or \"max\"");
  }
  return found->get<double>();
}

std::optional<double> fps_of(const json& message) {
  const auto found = message.find("fps");
  if (found == message.end()) return 30.0;
  if (*found == "max") return std::nullopt;
  if (!found->is_number() || !(found->get<double>() > 0.0 && found->get<double>() <= max_fps)) {
    throw invalid_field("/fps", "fps is a number in (0, " + std::to_string(static_cast<int>(max_fps)) +
                                    "] or \"max\"");
  }
  return found->get<double>();
}

command parse(const std::string& message) {
  const json m = parse_object(message);
  const auto type = field<std::string>(m, "type");
  if (type == "start") {
    const auto found = m.find("simulation");
    if (found == m.end() || !found->is_object()) {
      throw invalid_field("/simulation",
                          "start needs \"simulation\": the body of POST /api/v1/simulations");
    }
    return start{*found, fps_of(m), speed_of(m)};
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
