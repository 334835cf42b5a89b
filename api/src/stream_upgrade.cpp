#include "formation/api/stream_upgrade.hpp"

#include <charconv>
#include <cmath>
#include <string_view>

#include "formation/api/http_types.hpp"
#include "formation/api/problem.hpp"
#include "formation/api/stream_protocol.hpp"

namespace formation::api::stream {
namespace {

// A query value as the start message's field would carry it: "max" as the
// text, a number only when the whole value is one (so "2x" is not 2), any
// other text as itself, which speed_of and fps_of reject by name.
json pace_value(const std::string& text) {
  if (text == "max") return text;
  double v = 0.0;
  const char* end = text.data() + text.size();
  const auto [stop, error] = std::from_chars(text.data(), end, v);
  if (error == std::errc() && stop == end && std::isfinite(v)) return v;
  return text;
}

// The start message's wording, as a 400: a query is not a JSON body, so
// there is no pointer to name.
template <class read>
auto as_query_error(read&& r) {
  try {
    return r();
  } catch (const api_error& e) {
    throw bad_request(std::string("the query's ") + e.what());
  }
}

json start_body(const std::string& text, const limits& bounds) {
  if (text.size() > bounds.max_body_bytes) {
    throw api_error(413, "body-too-large", "Content Too Large",
                    "?start= exceeds " + std::to_string(bounds.max_body_bytes) + " bytes");
  }
  return parse_object(text, bounds.max_json_depth,
                      "?start= (the URL-encoded JSON body of POST /api/v1/simulations)");
}

}  // namespace

pacer::settings pacing_of_query(const std::string& query) {
  json fields = json::object();
  for (const char* name : {"speed", "fps"}) {
    if (const auto v = query_parameter(query, name)) fields[name] = pace_value(*v);
  }
  return as_query_error([&] {
    pacer::settings out;
    out.speed = speed_of(fields);
    out.fps = fps_of(fields);
    return out;
  });
}

bool desired_of_query(const std::string& query) {
  const auto v = query_parameter(query, "desired");
  if (!v) return false;
  const json field = *v == "true" ? json(true) : *v == "false" ? json(false) : json(*v);
  return as_query_error([&] { return desired_of(json{{"desired", field}}); });
}

foxglove_upgrade foxglove_of_query(const std::string& query, const limits& bounds) {
  std::optional<std::string> id = query_parameter(query, "simulation");
  const std::optional<std::string> start = query_parameter(query, "start");
  if (id.has_value() == start.has_value()) {
    throw bad_request(
        "/foxglove shows one run: ?simulation=<id> replays a stored one, ?start=<URL-encoded body "
        "of POST /api/v1/simulations> runs one live");
  }
  if (id && id->empty()) throw bad_request("?simulation= needs a simulation id");
  foxglove_upgrade out;
  if (id) {
    out.simulation_id = std::move(id);
  } else {
    out.simulation = start_body(*start, bounds);
  }
  out.pacing = pacing_of_query(query);
  return out;
}

}  // namespace formation::api::stream
