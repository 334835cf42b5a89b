#pragma once
// Internal: one WebSocket stream of GET /api/v1/stream (issue #5, work in
// progress on this branch): the client's start message runs a simulation
// on a thread of its own; its samples become frames in a bounded
// newest-wins queue (api::frame_queue) written on the connection's strand;
// then the summary. stop ends the run; pause/resume and speed change the
// pacing clock; retarget ends the current segment and the run continues
// from the state reached with the new formation. (Replay and Foxglove are
// not done yet.)
#include <atomic>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "formation/api/frame_queue.hpp"
#include "formation/core/formation.hpp"
#include "server_state.hpp"

namespace formation::server {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;

class websocket_session : public std::enable_shared_from_this<websocket_session> {
 public:
  websocket_session(beast::tcp_stream&& stream, server_state& state);
  ~websocket_session();
  void run(http::request<http::string_body> upgrade);
  // GET /api/v1/simulations/{id}/stream: replay a stored run, paced by
  // ?speed= (simulated seconds per wall second, or "max"; default 1).
  void replay(http::request<http::string_body> upgrade, std::string id);

 private:
  void read();
  void on_message(const std::string& text);
  void start_run(const std::string& text);
  void start_replay(const std::string& id);
  void send_control(std::string message);  // never dropped: summaries, errors
  void send_frame(std::string frame);      // dropped when the reader is slow
  void write_next();
  void fail(int close_code, const std::string& problem_json);

  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  server_state& state_;
  api::frame_queue frames_{8};
  std::deque<std::string> control_;
  std::string writing_;
  bool write_in_flight_ = false;
  bool closing_ = false;
  std::atomic<bool> stop_{false};
  // Shared with the run thread: pause and the pacing clock (simulated time
  // sim_anchor_ was reached at wall time wall_anchor_; speed_ ≤ 0: "max").
  std::mutex pacing_mutex_;
  std::condition_variable pacing_changed_;
  bool paused_ = false;
  double speed_ = 1.0;
  double sim_anchor_ = 0.0;
  std::chrono::steady_clock::time_point wall_anchor_;
  double last_t_ = 0.0;
  std::optional<core::desired_formation> retarget_;  // taken by the run thread
  int agents_ = 0;
  bool pace(double t);
  std::thread run_;
  long seq_ = 0;
};

}  // namespace formation::server
