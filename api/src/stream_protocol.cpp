#include "formation/api/stream_protocol.hpp"

#include <cmath>

#include "formation/api/json_text.hpp"
#include "formation/api/problem.hpp"

namespace formation::api::stream {

namespace {

// 1000 as "1000", 0.001 as "0.001".
std::string bound_text(double v) {
  return v == std::trunc(v) ? std::to_string(static_cast<long>(v)) : json(v).dump();
}

// A pacing value: "max" (none) or a number in [low, high].
std::optional<double> pace_of(const json& message, const char* key, double fallback, double low,
                              double high) {
  const auto found = message.find(key);
  if (found == message.end()) return fallback;
  if (*found == "max") return std::nullopt;
  const bool within =
      found->is_number() && found->get<double>() >= low && found->get<double>() <= high;
  if (!within) {
    throw invalid_field(std::string("/") + key, std::string(key) + " is a number in [" +
                                                    bound_text(low) + ", " + bound_text(high) +
                                                    "] or \"max\"");
  }
  return found->get<double>();
}

}  // namespace

std::optional<double> speed_of(const json& message) {
  return pace_of(message, "speed", 1.0, min_speed, max_speed);
}

std::optional<double> fps_of(const json& message) {
  return pace_of(message, "fps", 30.0, min_fps, max_fps);
}

bool desired_of(const json& message) {
  const auto found = message.find("desired");
  if (found == message.end()) return false;
  if (!found->is_boolean()) throw invalid_field("/desired", "desired is true or false");
  return found->get<bool>();
}

command parse(const std::string& message, int max_depth) {
  const json m = parse_object(message, max_depth, "the message");
  const auto type = field<std::string>(m, "type");
  if (type == "start") {
    allow_only(m, {"type", "simulation", "fps", "speed", "desired"});
    const auto found = m.find("simulation");
    if (found == m.end() || !found->is_object()) {
      throw invalid_field("/simulation",
                          "start needs \"simulation\": the body of POST /api/v1/simulations");
    }
    return start{*found, fps_of(m), speed_of(m), desired_of(m)};
  }
  if (type == "pause" || type == "resume" || type == "stop") allow_only(m, {"type"});
  if (type == "pause") return pause{};
  if (type == "resume") return resume{};
  if (type == "stop") return stop{};
  if (type == "speed") {
    allow_only(m, {"type", "speed"});
    if (!m.contains("speed")) throw invalid_field("/speed", "\"speed\" is required");
    return set_speed{speed_of(m)};
  }
  if (type == "retarget") {
    allow_only(m, {"type", "formation"});
    const auto found = m.find("formation");
    if (found == m.end() || !found->is_object()) {
      throw invalid_field("/formation", "retarget needs \"formation\": a formation spec");
    }
    return retarget{*found};
  }
  throw invalid_field("/type", "unknown message type \"" + type +
                                   "\": start, pause, resume, stop, speed or retarget");
}

std::string frame(long seq, const core::simulation_sample& s, int segment,
                  const core::cvector* desired, long dropped) {
  std::string out = R"({"type":"frame","seq":)";
  out.reserve(80 + static_cast<std::size_t>(desired ? 3 : 2) * 48 *
                       static_cast<std::size_t>(s.z.size()));
  text::append_integer(out, seq);
  out += R"(,"segment":)";
  text::append_integer(out, segment);
  out += R"(,"t":)";
  text::append_number(out, s.t);
  out += R"(,"z":)";
  text::append_complex_vector(out, s.z);
  out += R"(,"xi":)";
  text::append_complex_vector(out, s.xi);
  out += R"(,"error":)";
  text::append_number(out, s.error);
  out += R"(,"min_distance":)";
  text::append_number(out, s.min_distance);
  if (s.velocity.size() > 0) {
    out += R"(,"velocity":)";
    text::append_complex_vector(out, s.velocity);
  }
  if (desired != nullptr) {
    out += R"(,"desired":)";
    text::append_complex_vector(out, *desired);
  }
  if (dropped > 0) {
    out += R"(,"dropped":)";
    text::append_integer(out, dropped);
  }
  out += '}';
  return out;
}

void stamp_dropped(std::string& frame_text, long dropped) {
  frame_text.pop_back();
  frame_text += ",\"dropped\":";
  text::append_integer(frame_text, dropped);
  frame_text += '}';
}

json error_message(const api_error& problem) {
  return {{"type", "error"}, {"problem", problem_document(problem)}};
}

}  // namespace formation::api::stream
