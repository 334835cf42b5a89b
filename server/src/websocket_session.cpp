#include "websocket_session.hpp"

#include <boost/asio/post.hpp>
#include <chrono>
#include <limits>

#include "formation/api/formation_json.hpp"
#include "formation/api/problem.hpp"
#include "formation/api/simulation_json.hpp"
#include "formation/api/stream_protocol.hpp"

namespace formation::server {

websocket_session::websocket_session(beast::tcp_stream&& stream, server_state& state)
    : ws_(std::move(stream)), state_(state) {}

websocket_session::~websocket_session() {
  stop_ = true;
  pacing_changed_.notify_all();
  if (!run_.joinable()) return;
  // The run thread may hold the last reference itself.
  if (run_.get_id() == std::this_thread::get_id()) {
    run_.detach();
  } else {
    run_.join();
  }
}

void websocket_session::run(http::request<http::string_body> upgrade) {
  ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
  ws_.read_message_max(64 * 1024);
  state_.service.metrics().stream_opened();
  ws_.async_accept(upgrade, [self = shared_from_this()](beast::error_code ec) {
    if (ec) return self->state_.service.metrics().stream_closed();
    self->read();
  });
}

void websocket_session::replay(http::request<http::string_body> upgrade, std::string id) {
  const auto speed = api::query_parameter(api::split(std::string(upgrade.target())).query, "speed");
  if (speed && *speed != "max") {
    try {
      speed_ = std::stod(*speed);
    } catch (const std::exception&) {
      speed_ = 1.0;
    }
  } else {
    speed_ = speed ? 0.0 : 1.0;
  }
  ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
  ws_.read_message_max(64 * 1024);
  state_.service.metrics().stream_opened();
  ws_.async_accept(upgrade, [self = shared_from_this(), id](beast::error_code ec) {
    if (ec) return self->state_.service.metrics().stream_closed();
    self->start_replay(id);
    self->read();
  });
}

void websocket_session::start_replay(const std::string& id) {
  const std::optional<nlohmann::json> doc = state_.service.db().get("simulations", id);
  const std::optional<std::string> stored = state_.service.db().get_blob(id);
  if (!doc || !stored) {
    return fail(1008, api::problem_response(
                          api::not_found("no stored trajectory for simulation \"" + id + "\""))
                          .body);
  }
  const core::desired_formation goal = api::formation_from_spec(
      doc->at("request").at("formation"), state_.service.bounds(), "/formation");
  auto trajectory = std::make_shared<nlohmann::json>(nlohmann::json::parse(*stored));
  {
    const std::lock_guard lock(pacing_mutex_);
    sim_anchor_ = last_t_ = trajectory->at("t").at(0).get<double>();
    wall_anchor_ = std::chrono::steady_clock::now();
  }
  const nlohmann::json stored_summary = doc->value("summary", nlohmann::json::object());
  run_ = std::thread([self = shared_from_this(), trajectory, goal, id, stored_summary] {
    const nlohmann::json& t = trajectory->at("t");
    for (std::size_t k = 0; k < t.size(); ++k) {
      core::simulation_sample s;
      s.t = t[k].get<double>();
      if (!self->pace(s.t)) break;
      s.z = trajectory->at("z").at(k).get<core::cvector>();
      s.xi = trajectory->at("xi").at(k).get<core::cvector>();
      if (trajectory->contains("velocity")) {
        s.velocity = trajectory->at("velocity").at(k).get<core::cvector>();
      }
      s.error = (s.z - goal.desired(s.t).position).norm();
      s.min_distance = std::numeric_limits<double>::infinity();
      for (Eigen::Index i = 0; i < s.z.size(); ++i) {
        for (Eigen::Index j = i + 1; j < s.z.size(); ++j) {
          s.min_distance = std::min(s.min_distance, std::abs(s.z(i) - s.z(j)));
        }
      }
      boost::asio::post(self->ws_.get_executor(),
                        [self, frame = api::stream::frame(0, s)]() mutable {
                          self->send_frame(std::move(frame));
                        });
    }
    nlohmann::json summary = {
        {"type", "summary"}, {"simulation_id", id}, {"summary", stored_summary}};
    boost::asio::post(self->ws_.get_executor(), [self, message = summary.dump()]() mutable {
      self->send_control(std::move(message));
    });
  });
}

void websocket_session::read() {
  ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
    if (ec) {  // closed, reset, too big (1009 is sent by Beast), timeout
      self->stop_ = true;
      self->pacing_changed_.notify_all();
      self->state_.service.metrics().stream_closed();
      return;
    }
    if (!self->ws_.got_text()) {
      self->buffer_.consume(self->buffer_.size());
      return self->fail(1003, api::problem_response(api::bad_request("text messages only")).body);
    }
    std::string text = beast::buffers_to_string(self->buffer_.data());
    self->buffer_.consume(self->buffer_.size());
    self->on_message(text);
    if (!self->closing_) self->read();
  });
}

void websocket_session::on_message(const std::string& text) {
  try {
    const api::stream::command c = api::stream::parse(text);
    if (std::holds_alternative<api::stream::start>(c)) {
      if (run_.joinable() || closing_) throw api::bad_request("the stream has already started");
      return start_run(text);
    }
    if (std::holds_alternative<api::stream::stop>(c)) {
      stop_ = true;
      pacing_changed_.notify_all();
      return;
    }
    if (std::holds_alternative<api::stream::pause>(c) ||
        std::holds_alternative<api::stream::resume>(c) ||
        std::holds_alternative<api::stream::set_speed>(c)) {
      const std::lock_guard lock(pacing_mutex_);
      // re-anchor the clock where the run is now
      sim_anchor_ = last_t_;
      wall_anchor_ = std::chrono::steady_clock::now();
      if (std::holds_alternative<api::stream::pause>(c)) paused_ = true;
      if (std::holds_alternative<api::stream::resume>(c)) paused_ = false;
      if (const auto* s = std::get_if<api::stream::set_speed>(&c)) speed_ = s->speed.value_or(0.0);
      pacing_changed_.notify_all();
      return;
    }
    if (const auto* r = std::get_if<api::stream::retarget>(&c)) {
      if (!run_.joinable()) throw api::bad_request("retarget needs a started stream");
      core::desired_formation next =
          api::formation_from_spec(r->formation, state_.service.bounds(), "/formation");
      if (next.size() != agents_) {
        throw api::invalid_field("/formation",
                                 "the new formation has " + std::to_string(next.size()) +
                                     " points, the stream " + std::to_string(agents_) + " agents");
      }
      const std::lock_guard lock(pacing_mutex_);
      retarget_.emplace(std::move(next));
      pacing_changed_.notify_all();
      return;
    }
  } catch (const api::api_error& e) {
    send_control(nlohmann::json{{"type", "error"},
                                {"problem", nlohmann::json::parse(api::problem_response(e).body)}}
                     .dump());
  }
}

void websocket_session::start_run(const std::string& text) {
  const auto s = std::get<api::stream::start>(api::stream::parse(text));
  auto setup = std::make_shared<api::simulation_setup>(
      api::simulation_from_request(s.simulation, state_.service.db(), state_.service.bounds()));
  {
    const std::lock_guard lock(pacing_mutex_);
    speed_ = s.speed.value_or(0.0);
    sim_anchor_ = last_t_ = setup->options.start_time;
    wall_anchor_ = std::chrono::steady_clock::now();
  }
  agents_ = setup->dynamics.size();
  run_ = std::thread([self = shared_from_this(), setup] {
    core::formation_dynamics dynamics = setup->dynamics;
    core::initial_condition initial = setup->initial;
    core::simulation_options options = setup->options;
    const double end = options.start_time + options.duration;
    double emitted = -std::numeric_limits<double>::infinity();
    core::simulation_result result;
    for (;;) {  // one segment per formation
      result = core::simulate(dynamics, initial, options, [&](const core::simulation_sample& x) {
        if (!self->pace(x.t)) return false;  // stop, or a retarget: the segment ends
        if (x.t > emitted) {                 // a new segment starts where the last one ended
          emitted = x.t;
          boost::asio::post(self->ws_.get_executor(),
                            [self, frame = api::stream::frame(0, x)]() mutable {
                              self->send_frame(std::move(frame));
                            });
        }
        return true;
      });
      std::optional<core::desired_formation> next;
      {
        const std::lock_guard lock(self->pacing_mutex_);
        next.swap(self->retarget_);
      }
      const core::simulation_sample& last = result.samples.back();
      if (!next || self->stop_ || last.t >= end) break;
      initial = {last.z,
                 dynamics.is_double() ? std::optional<core::cvector>(last.velocity) : std::nullopt};
      options.start_time = last.t;
      options.duration = end - last.t;
      dynamics = core::formation_dynamics(dynamics.phi(), dynamics.d(), std::move(*next),
                                          dynamics.radii(), dynamics.d2());
    }
    nlohmann::json summary = {{"type", "summary"}, {"summary", api::summary_json(result.summary)}};
    boost::asio::post(self->ws_.get_executor(), [self, message = summary.dump()]() mutable {
      self->send_control(std::move(message));
    });
  });
}

// Blocks the run thread while paused, and until simulated time t is due on
// the pacing clock; wakes at once for stop, pause, resume, speed and
// retarget. false: end the segment (stop or retarget).
bool websocket_session::pace(double t) {
  std::unique_lock lock(pacing_mutex_);
  for (;;) {
    if (stop_ || retarget_) return false;
    if (paused_) {
      pacing_changed_.wait(lock);
      continue;
    }
    if (speed_ <= 0.0) break;  // "max"
    const auto due = wall_anchor_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>((t - sim_anchor_) / speed_));
    if (pacing_changed_.wait_until(lock, due) == std::cv_status::timeout) break;
  }
  last_t_ = t;
  return true;
}

void websocket_session::send_control(std::string message) {
  control_.push_back(std::move(message));
  write_next();
}

void websocket_session::send_frame(std::string frame) {
  frames_.push(std::move(frame));
  write_next();
}

void websocket_session::write_next() {
  if (write_in_flight_ || closing_) return;
  if (!control_.empty()) {
    writing_ = std::move(control_.front());
    control_.pop_front();
  } else if (auto taken = frames_.take()) {
    // seq and dropped are stamped here, where the order is known
    nlohmann::json f = nlohmann::json::parse(taken->frame);
    f["seq"] = seq_++;
    if (taken->dropped_before > 0) f["dropped"] = taken->dropped_before;
    writing_ = f.dump();
  } else {
    return;
  }
  write_in_flight_ = true;
  ws_.text(true);
  ws_.async_write(boost::asio::buffer(writing_),
                  [self = shared_from_this()](beast::error_code ec, std::size_t) {
                    self->write_in_flight_ = false;
                    if (ec) {
                      self->stop_ = true;
                      return;
                    }
                    self->write_next();
                  });
}

void websocket_session::fail(int close_code, const std::string& problem_json) {
  closing_ = true;
  stop_ = true;
  auto message = std::make_shared<std::string>(
      nlohmann::json{{"type", "error"}, {"problem", nlohmann::json::parse(problem_json)}}.dump());
  ws_.text(true);
  ws_.async_write(boost::asio::buffer(*message), [self = shared_from_this(), message, close_code](
                                                     beast::error_code, std::size_t) {
    self->ws_.async_close(websocket::close_reason(static_cast<websocket::close_code>(close_code)),
                          [self](beast::error_code) {});
  });
}

}  // namespace formation::server
