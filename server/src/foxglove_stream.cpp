#include "foxglove_stream.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <limits>

#include "formation/api/foxglove_protocol.hpp"
#include "formation/api/problem.hpp"

namespace formation::server {
namespace {

using api::json;
using namespace api::foxglove;

std::string problem_json(const api::api_error& e) { return api::problem_response(e).body; }

// The same for every connection of this process, so that a client can tell
// a reconnection from a restarted server.
const std::string& session_id() {
  static const std::string id =
      std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(
                         std::chrono::system_clock::now().time_since_epoch())
                         .count());
  return id;
}

std::string pace_text(const std::optional<double>& v) { return v ? json(*v).dump() : "max"; }

// --- The query ---

// A query value as a start message's field: a number if it reads as one,
// else the text itself (which speed_of / fps_of reject by name).
json query_value(const std::string& text) {
  if (text == "max") return text;
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {  // not a number: reported below by its field
  }
  return text;
}

// Out of bounds is a 400, as for a replay's query on /api/v1/simulations/{id}/stream.
api::stream::pacer::settings pacing_of(const std::string& query) {
  json fields = json::object();
  for (const char* name : {"speed", "fps"}) {
    if (const auto v = api::query_parameter(query, name)) fields[name] = query_value(*v);
  }
  try {
    return {.speed = api::stream::speed_of(fields), .fps = api::stream::fps_of(fields)};
  } catch (const api::api_error& e) {
    throw api::bad_request(e.what());
  }
}

json start_body(const std::string& text, const api::limits& bounds) {
  // The query escapes the body's size limit: it comes with the header.
  if (text.size() > bounds.max_body_bytes) {
    throw api::api_error(413, "body-too-large", "Content Too Large",
                         "?start= exceeds " + std::to_string(bounds.max_body_bytes) + " bytes");
  }
  return api::parse_object(text, bounds.max_json_depth,
                           "?start= (the URL-encoded JSON body of POST /api/v1/simulations)");
}

}  // namespace

foxglove_source foxglove_source::from_query(const std::string& query, const api::limits& bounds) {
  std::optional<std::string> id = api::query_parameter(query, "simulation");
  const std::optional<std::string> start = api::query_parameter(query, "start");
  if (id.has_value() == start.has_value()) {
    throw api::bad_request(
        "/foxglove shows one run: ?simulation=<id> replays a stored one, ?start=<URL-encoded body "
        "of POST /api/v1/simulations> runs one live");
  }
  if (id && id->empty()) throw api::bad_request("?simulation= needs a simulation id");
  foxglove_source out;
  if (id) {
    out.simulation_id = std::move(id);
  } else {
    out.simulation = start_body(*start, bounds);
  }
  out.pacing = pacing_of(query);
  return out;
}

std::vector<foxglove_stream::subscription> foxglove_stream::subscription_table::snapshot() {
  const std::lock_guard lock(mutex);
  return list;
}

foxglove_stream::foxglove_stream(beast::tcp_stream&& stream, server_state& state,
                                 foxglove_source source)
    : stream_connection(std::move(stream), state), source_(std::move(source)) {}

std::string foxglove_stream::error_text(const std::string& problem) {
  const json p = json::parse(problem);
  return status_json(2, problem_message(p), p.value("type", std::string("error")));
}

void foxglove_stream::warn(int level, const std::string& text, const std::string& id) {
  send_now({status_json(level, text, id)});
}

void foxglove_stream::open() {
  json metadata = {{"source", source_.simulation_id ? "replay" : "live"},
                   {"speed", pace_text(source_.pacing.speed)},
                   {"fps", pace_text(source_.pacing.fps)}};
  if (source_.simulation_id) metadata["simulation_id"] = *source_.simulation_id;
  send_now({json{{"op", "serverInfo"},
                 {"name", "formation-server"},
                 {"capabilities", json::array()},
                 {"supportedEncodings", json::array({"json"})},
                 {"metadata", std::move(metadata)},
                 {"sessionId", session_id()}}
                .dump()});
  send_now({advertisement().dump()});
  expect_start("subscribe");  // what starts the run
}

void foxglove_stream::on_text(const std::string& text) {
  try {
    const json m = api::parse_object(text, state_.service.bounds().max_json_depth,
                                     "the message");
    const auto op = api::field<std::string>(m, "op");
    if (op == "subscribe") return subscribe(m);
    if (op == "unsubscribe") return unsubscribe(m);
    throw api::invalid_field(
        "/op", "unsupported op \"" + op + "\": this server takes subscribe and unsubscribe");
  } catch (const std::exception&) {
    send_now({error_text(problem_json(api::current_problem()))});  // the stream goes on
  }
}

// Clients send no binary messages to a server without clientPublish or
// services; an error, but the stream goes on.
void foxglove_stream::on_binary(const std::string&) {
  send_now({error_text(problem_json(
      api::bad_request("this server takes no binary messages (no clientPublish, no services)")))});
}

// Each entry stands alone: a bad one is reported, the others are taken.
void foxglove_stream::subscribe(const json& request) {
  api::allow_only(request, {"op", "subscriptions"});
  const auto found = request.find("subscriptions");
  if (found == request.end() || !found->is_array()) {
    throw api::invalid_field("/subscriptions",
                             "subscribe needs \"subscriptions\": [{id, channelId}]");
  }
  bool added = false;
  for (std::size_t k = 0; k < found->size(); ++k) {
    const json& entry = (*found)[k];
    const std::string at = "/subscriptions/" + std::to_string(k);
    try {
      api::allow_only(entry, {"id", "channelId"}, at);
      if (!entry.is_object() || !entry.contains("id") || !entry["id"].is_number_unsigned() ||
          entry["id"].get<std::uint64_t>() > std::numeric_limits<std::uint32_t>::max()) {
        throw api::invalid_field(at + "/id", "a subscription id is a uint32");
      }
      const auto id = entry["id"].get<std::uint32_t>();
      const json channel_id = entry.value("channelId", json());
      if (!channel_id.is_number_integer() || channel_id.get<long>() < 1 ||
          channel_id.get<long>() > channel_count) {
        throw api::invalid_field(at + "/channelId", "no such channel: the channels are 1 to " +
                                                        std::to_string(channel_count));
      }
      const int c = channel_id.get<int>();
      const std::lock_guard lock(subscriptions_->mutex);
      for (const subscription& s : subscriptions_->list) {
        if (s.id == id) {
          throw api::invalid_field(at + "/id", "subscription " + std::to_string(id) + " is in use");
        }
        if (s.channel == c) {
          throw api::invalid_field(
              at + "/channelId",
              "channel " + std::to_string(c) + " already has subscription " + std::to_string(s.id));
        }
      }
      subscriptions_->list.push_back({id, c});
      added = true;
    } catch (const std::exception&) {
      send_now({error_text(problem_json(api::current_problem()))});
    }
  }
  if (added && !started_) schedule_start();
}

void foxglove_stream::unsubscribe(const json& request) {
  api::allow_only(request, {"op", "subscriptionIds"});
  const auto found = request.find("subscriptionIds");
  if (found == request.end() || !found->is_array()) {
    throw api::invalid_field("/subscriptionIds", "unsubscribe needs \"subscriptionIds\": [id]");
  }
  for (const json& id : *found) {
    std::size_t removed = 0;
    {
      const std::lock_guard lock(subscriptions_->mutex);
      removed =
          std::erase_if(subscriptions_->list, [&id](const subscription& s) { return id == s.id; });
    }
    if (removed == 0) {
      warn(1, "no subscription " + id.dump() + " to unsubscribe", "unsubscribe");
    }
  }
}

// Shortly after the first subscription: a client subscribes channel by
// channel, and every channel should see the run from its start.
void foxglove_stream::schedule_start() {
  started_ = true;
  clear_start_deadline();
  start_timer_.emplace(executor());
  start_timer_->expires_after(subscribe_grace);
  auto self = std::static_pointer_cast<foxglove_stream>(shared_from_this());
  start_timer_->async_wait([self](beast::error_code ec) {
    if (!ec && !self->closing()) self->start_producer();
  });
}

void foxglove_stream::start_producer() {
  // Before the producer starts: its thread reads pacer_ in hand().
  auto clock = producing(source_.pacing);
  auto self = std::static_pointer_cast<foxglove_stream>(shared_from_this());
  off_strand([self, clock, emit = emitter(), done = finisher()]() mutable {
    try {
      const foxglove_source& source = self->source_;
      if (source.simulation_id) {
        api::stream::start_replay(self->state_.service, *source.simulation_id, clock,
                                  std::move(emit), std::move(done));
        return;
      }
      const api::stream::live_stream live = api::stream::start_live(
          self->state_.service,
          api::stream::start{*source.simulation, source.pacing.fps, source.pacing.speed}, clock,
          std::move(emit), std::move(done));
      self->on_strand([self, id = live.simulation_id, n = live.agents] {
        self->warn(0, "simulation " + id + " started with " + std::to_string(n) + " agents",
                   "started");
      });
    } catch (const std::exception&) {
      const api::api_error problem = api::current_problem();
      self->on_strand([self, text = problem_json(problem), internal = problem.status() >= 500] {
        self->fail(text, internal ? websocket::close_code::internal_error
                                  : websocket::close_code::policy_error);
      });
    }
  });
}

// One frame per sample: a Message Data for each subscription at that moment,
// each channel's payload encoded once.
api::stream::emit_fn foxglove_stream::emitter() {
  std::weak_ptr<stream_connection> to = shared_from_this();
  return [to, table = subscriptions_](const core::simulation_sample& s,
                                      const core::desired_formation& goal, int) {
    const std::vector<subscription> subs = table->snapshot();
    if (subs.empty()) return;  // all unsubscribed: a frame needs a message
    const std::uint64_t ns = nanoseconds(s.t);
    std::array<std::optional<std::string>, channel_count + 1> payloads;
    frame f;
    f.reserve(subs.size());
    for (const subscription& sub : subs) {
      auto& p = payloads.at(static_cast<std::size_t>(sub.channel));
      if (!p) p = payload(sub.channel, s, goal, ns);
      f.push_back({message_data(sub.id, ns, *p), true});
    }
    hand(to, std::move(f));
  };
}

// The producer's last message, on the strand: the summary closes normally,
// an error with 1008 (the request) or 1011 (the server).
api::stream::done_fn foxglove_stream::finisher() {
  std::weak_ptr<foxglove_stream> to = std::static_pointer_cast<foxglove_stream>(shared_from_this());
  return [to](api::stream::ending e) {
    const auto self = to.lock();
    if (!self) return;
    const websocket::close_code code = close_code_of(e);
    self->on_strand([self, text = ending_status(e.message), code]() mutable {
      self->send_last({std::move(text)}, code);
    });
  };
}

}  // namespace formation::server
