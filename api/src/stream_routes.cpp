#include "formation/api/stream_upgrade.hpp"
#include "routes.hpp"

// The WebSocket upgrades (docs/streaming.md; api/asyncapi.json): each reads
// its path and query into what the transport opens.
namespace formation::api::detail {
namespace {

stream::upgrade open_live(const request&, const path_params&) { return stream::live_upgrade{}; }

stream::upgrade open_replay(const request& r, const path_params& params) {
  const std::string query = split(r.target).query;
  return stream::replay_upgrade{params.at("id"), stream::pacing_of_query(query),
                                stream::desired_of_query(query)};
}

stream::upgrade open_foxglove(const request& r, const limits& bounds) {
  return stream::foxglove_of_query(split(r.target).query, bounds);
}

}  // namespace

void add_stream_routes(router& r, const limits& bounds) {
  r.add_upgrade("/api/v1/stream", stream::json_protocol, open_live);
  r.add_upgrade("/api/v1/simulations/{id}/stream", stream::json_protocol, open_replay);
  r.add_upgrade(
      "/foxglove", stream::foxglove_protocol,
      [&bounds](const request& q, const path_params&) { return open_foxglove(q, bounds); });
}

}  // namespace formation::api::detail
