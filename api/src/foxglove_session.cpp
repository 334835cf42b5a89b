#include "formation/api/foxglove_session.hpp"

#include <array>
#include <limits>
#include <optional>

namespace formation::api::foxglove {
namespace {

std::string pace_text(const std::optional<double>& v) { return v ? json(*v).dump() : "max"; }

}  // namespace

json server_info(const stream::foxglove_upgrade& source, const std::string& session_id) {
  json metadata = {{"source", source.simulation_id ? "replay" : "live"},
                   {"speed", pace_text(source.pacing.speed)},
                   {"fps", pace_text(source.pacing.fps)}};
  if (source.simulation_id) metadata["simulation_id"] = *source.simulation_id;
  return {{"op", "serverInfo"},
          {"name", "formation-server"},
          {"capabilities", json::array()},
          {"supportedEncodings", json::array({"json"})},
          {"metadata", std::move(metadata)},
          {"sessionId", session_id}};
}

std::string error_status(const api_error& problem) {
  return status_json(2, problem_message(problem_document(problem)),
                     "urn:formation:problem:" + problem.slug());
}

subscription_table::outcome subscription_table::on_text(const std::string& text, int max_depth) {
  outcome out;
  try {
    const json m = parse_object(text, max_depth, "the message");
    const auto op = field<std::string>(m, "op");
    if (op == "subscribe") {
      subscribe(m, out);
    } else if (op == "unsubscribe") {
      unsubscribe(m, out);
    } else {
      throw invalid_field(
          "/op", "unsupported op \"" + op + "\": this server takes subscribe and unsubscribe");
    }
  } catch (const std::exception&) {
    out.replies.push_back(error_status(current_problem()));
  }
  return out;
}

void subscription_table::subscribe(const json& request, outcome& out) {
  allow_only(request, {"op", "subscriptions"});
  const auto found = request.find("subscriptions");
  if (found == request.end() || !found->is_array()) {
    throw invalid_field("/subscriptions", "subscribe needs \"subscriptions\": [{id, channelId}]");
  }
  for (std::size_t k = 0; k < found->size(); ++k) {
    try {
      add((*found)[k], "/subscriptions/" + std::to_string(k));
      out.added = true;
    } catch (const std::exception&) {
      out.replies.push_back(error_status(current_problem()));
    }
  }
}

// One entry {id: uint32, channelId: 1..channel_count}, neither in use.
void subscription_table::add(const json& entry, const std::string& at) {
  allow_only(entry, {"id", "channelId"}, at);
  if (!entry.is_object() || !entry.contains("id") || !entry["id"].is_number_unsigned() ||
      entry["id"].get<std::uint64_t>() > std::numeric_limits<std::uint32_t>::max()) {
    throw invalid_field(at + "/id", "a subscription id is a uint32");
  }
  const auto id = entry["id"].get<std::uint32_t>();
  const json channel_id = entry.value("channelId", json());
  if (!channel_id.is_number_integer() || channel_id.get<long>() < 1 ||
      channel_id.get<long>() > channel_count) {
    throw invalid_field(at + "/channelId",
                        "no such channel: the channels are 1 to " + std::to_string(channel_count));
  }
  const int c = channel_id.get<int>();
  const std::lock_guard lock(mutex_);
  for (const subscription& s : list_) {
    if (s.id == id) {
      throw invalid_field(at + "/id", "subscription " + std::to_string(id) + " is in use");
    }
    if (s.channel == c) {
      throw invalid_field(
          at + "/channelId",
          "channel " + std::to_string(c) + " already has subscription " + std::to_string(s.id));
    }
  }
  list_.push_back({id, c});
}

void subscription_table::unsubscribe(const json& request, outcome& out) {
  allow_only(request, {"op", "subscriptionIds"});
  const auto found = request.find("subscriptionIds");
  if (found == request.end() || !found->is_array()) {
    throw invalid_field("/subscriptionIds", "unsubscribe needs \"subscriptionIds\": [id]");
  }
  for (const json& id : *found) {
    std::size_t removed = 0;
    {
      const std::lock_guard lock(mutex_);
      removed = std::erase_if(list_, [&id](const subscription& s) { return id == s.id; });
    }
    if (removed == 0) {
      out.replies.push_back(
          status_json(1, "no subscription " + id.dump() + " to unsubscribe", "unsubscribe"));
    }
  }
}

std::vector<subscription_table::subscription> subscription_table::snapshot() const {
  const std::lock_guard lock(mutex_);
  return list_;
}

std::vector<std::string> subscription_table::sample_messages(
    const core::simulation_sample& s, const core::desired_formation& goal) const {
  const std::vector<subscription> subs = snapshot();
  std::vector<std::string> out;
  if (subs.empty()) return out;
  const std::uint64_t ns = nanoseconds(s.t);
  std::array<std::optional<std::string>, channel_count + 1> payloads;
  out.reserve(subs.size());
  for (const subscription& sub : subs) {
    auto& p = payloads.at(static_cast<std::size_t>(sub.channel));
    if (!p) p = payload(sub.channel, s, goal, ns);
    out.push_back(message_data(sub.id, ns, *p));
  }
  return out;
}

}  // namespace formation::api::foxglove
