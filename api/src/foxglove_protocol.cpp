#include "formation/api/foxglove_protocol.hpp"

#include <array>
#include <cmath>

namespace formation::api::foxglove {
namespace {

// --- JSON Schemas of the channels (schemaEncoding "jsonschema") ---

json number_schema() { return {{"type", "number"}}; }

json time_schema() {
  return {{"type", "object"},
          {"title", "time"},
          {"properties",
           {{"sec", {{"type", "integer"}, {"minimum", 0}}},
            {"nsec", {{"type", "integer"}, {"minimum", 0}, {"maximum", 999999999}}}}}};
}

json points_schema() {
  return {{"type", "array"},
          {"items",
           {{"type", "object"}, {"properties", {{"x", number_schema()}, {"y", number_schema()}}}}}};
}

json agents_schema() {
  return {{"title", "formation.Agents"},
          {"description", "Agent positions z_i (and velocities for a double integrator)"},
          {"type", "object"},
          {"properties",
           {{"timestamp", time_schema()},
            {"positions", points_schema()},
            {"velocities", points_schema()}}}};
}

json desired_schema() {
  return {{"title", "formation.DesiredFormation"},
          {"description", "Desired positions z_d(t) of the formation being tracked"},
          {"type", "object"},
          {"properties", {{"timestamp", time_schema()}, {"positions", points_schema()}}}};
}

json metrics_schema() {
  return {{"title", "formation.Metrics"},
          {"description", "Tracking error |z - z_d(t)| and the closest pair's distance"},
          {"type", "object"},
          {"properties",
           {{"t", number_schema()},
            {"error", number_schema()},
            {"min_distance", {{"type", json::array({"number", "null"})}}}}}};
}

json vector3_schema(const char* title, std::initializer_list<const char*> axes) {
  json properties = json::object();
  for (const char* a : axes) {
    properties[a] = {{"type", "number"}, {"description", std::string(a) + " value"}};
  }
  return {{"title", title}, {"type", "object"}, {"properties", std::move(properties)}};
}

// foxglove.PosesInFrame as Foxglove publishes it (github.com/foxglove/schemas).
json poses_schema() {
  json position = vector3_schema("foxglove.Vector3", {"x", "y", "z"});
  position["description"] = "Point denoting position in 3D space";
  for (const char* a : {"x", "y", "z"}) {
    position["properties"][a]["description"] = std::string(a) + " coordinate length";
  }
  json orientation = vector3_schema("foxglove.Quaternion", {"x", "y", "z", "w"});
  orientation["description"] = "Quaternion denoting orientation in 3D space";
  json timestamp = time_schema();
  timestamp["description"] = "Timestamp of pose";
  // Built a level at a time: one initializer list nested this deep costs
  // clang-tidy's use-after-move analysis a minute.
  json pose = {
      {"title", "foxglove.Pose"},
      {"description", "A position and orientation for an object or reference frame in 3D space"},
      {"type", "object"}};
  pose["properties"] = {{"position", std::move(position)}, {"orientation", std::move(orientation)}};
  json poses = {{"type", "array"}, {"description", "Poses in 3D space"}};
  poses["items"] = std::move(pose);
  json out = {
      {"title", "foxglove.PosesInFrame"},
      {"description", "An array of timestamped poses for an object or reference frame in 3D space"},
      {"type", "object"}};
  out["properties"] = {{"timestamp", std::move(timestamp)},
                       {"frame_id",
                        {{"type", "string"},
                         {"description", "Frame of reference for pose position and orientation"}}},
                       {"poses", std::move(poses)}};
  return out;
}

json time_json(std::uint64_t ns) {
  return {{"sec", ns / 1'000'000'000}, {"nsec", ns % 1'000'000'000}};
}

json points_json(const core::cvector& z) {
  json out = json::array();
  for (Eigen::Index i = 0; i < z.size(); ++i)
    out.push_back({{"x", z(i).real()}, {"y", z(i).imag()}});
  return out;
}

json poses_json(const core::cvector& z, std::uint64_t ns) {
  const json identity = {{"x", 0.0}, {"y", 0.0}, {"z", 0.0}, {"w", 1.0}};
  json list = json::array();
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    list.push_back({{"position", {{"x", z(i).real()}, {"y", z(i).imag()}, {"z", 0.0}}},
                    {"orientation", identity}});
  }
  return {{"timestamp", time_json(ns)}, {"frame_id", "world"}, {"poses", std::move(list)}};
}

template <class Int>
void append_little_endian(std::string& out, Int value) {
  for (std::size_t b = 0; b < sizeof(Int); ++b) {
    out += static_cast<char>((value >> (8 * b)) & 0xff);
  }
}

}  // namespace

json advertisement() {
  struct row {
    channel id;
    const char* topic;
    json schema;
  };
  const std::array<row, channel_count> rows{{{agents, "/formation/agents", agents_schema()},
                                             {desired, "/formation/desired", desired_schema()},
                                             {metrics, "/formation/metrics", metrics_schema()},
                                             {poses, "/formation/poses", poses_schema()}}};
  json channels = json::array();
  for (const row& r : rows) {
    channels.push_back({{"id", r.id},
                        {"topic", r.topic},
                        {"encoding", "json"},
                        {"schemaName", r.schema.at("title")},
                        {"schema", r.schema.dump()},
                        {"schemaEncoding", "jsonschema"}});
  }
  return {{"op", "advertise"}, {"channels", std::move(channels)}};
}

// --- Payloads ---

// Simulated time on the nanosecond clock of Message Data (t ≥ 0).
std::uint64_t nanoseconds(double t) {
  return t > 0.0 ? static_cast<std::uint64_t>(std::llround(t * 1e9)) : 0;
}

std::string payload(int channel_id, const core::simulation_sample& s,
                    const core::desired_formation& goal, std::uint64_t ns) {
  switch (channel_id) {
    case agents: {
      json out = {{"timestamp", time_json(ns)}, {"positions", points_json(s.z)}};
      if (s.velocity.size() > 0) out["velocities"] = points_json(s.velocity);
      return out.dump();
    }
    case desired:
      return json{{"timestamp", time_json(ns)},
                  {"positions", points_json(goal.desired(s.t).position)}}
          .dump();
    case metrics:
      return json{{"t", s.t},
                  {"error", s.error},
                  {"min_distance", std::isfinite(s.min_distance) ? json(s.min_distance) : json()}}
          .dump();
    default:
      return poses_json(s.z, ns).dump();
  }
}

// Message Data: opcode 0x01, subscription id, timestamp, payload.
std::string message_data(std::uint32_t subscription, std::uint64_t ns, const std::string& body) {
  std::string out;
  out.reserve(1 + 4 + 8 + body.size());
  out += '\x01';
  append_little_endian(out, subscription);
  append_little_endian(out, ns);
  out += body;
  return out;
}

std::string status_json(int level, const std::string& message, const std::string& id) {
  return json{{"op", "status"}, {"level", level}, {"message", message}, {"id", id}}.dump();
}

// "Invalid field: … (/subscriptions/0/channelId)": the pointer says which entry.
std::string problem_message(const json& problem) {
  std::string text = problem.value("title", "Error") + ": " + problem.value("detail", "");
  for (const json& f : problem.value("errors", json::array())) {
    if (!f.value("pointer", "").empty()) text += " (" + f.value("pointer", "") + ")";
  }
  return text;
}

// The producer's last message as a status: the summary (level 0) or the error.
std::string ending_status(const json& m) {
  if (m.at("type") != "summary") return status_json(2, problem_message(m.at("problem")), "error");
  const json& summary = m.at("summary");
  const auto stop = summary.value("stop", std::string("unknown"));
  const std::string error =
      summary.contains("final_error") ? summary.at("final_error").dump() : "unknown";
  return status_json(0,
                     "simulation " + m.value("simulation_id", std::string()) + " ended: stop " +
                         stop + ", final error " + error,
                     "summary");
}

}  // namespace formation::api::foxglove
