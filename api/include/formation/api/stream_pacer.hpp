#pragma once
// The clock of one stream, shared by the thread that produces
// its frames (a simulation or a replay) and the connection that controls and
// writes them. Thread-safe.
//
// Simulated time t is due at wall time wall_anchor + (t − sim_anchor)/speed;
// pause, resume and speed changes re-anchor the clock where the stream is,
// so none of them makes it jump. At most fps frames leave per wall second:
// at a finite speed the samples in between are skipped, at speed "max" the
// producer waits. The producer also waits while too many frames are
// outstanding (handed to the connection, not yet written or dropped): at
// speed "max" a few (`window`), which is how the reader's pace sets the
// stream's; at a finite speed more than the connection's queue holds
// (`paced_window`), so that a slow reader's frames are dropped there, newest
// kept, while a stalled connection still cannot make the backlog grow.
// Both windows are also counted in bytes (`window_bytes`,
// `paced_window_bytes`): a frame may be handed only while the frames
// outstanding hold fewer bytes than the window, so at most the window plus
// one frame are outstanding, and one frame is always let through however
// large (docs/security.md, "Memory of streams").
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <memory>
#include <mutex>
#include <optional>

namespace formation::api::stream {

// The time a pacer reads and waits on: the steady clock, or one a test
// sets by hand.
class pacer_clock {
 public:
  using time_point = std::chrono::steady_clock::time_point;
  virtual ~pacer_clock() = default;
  [[nodiscard]] virtual time_point now() const = 0;
  // Waits on `changed`, `lock` released meanwhile, until it is notified or,
  // with a deadline, until then on this clock. It may return early: the
  // caller looks again.
  virtual void wait(std::condition_variable& changed, std::unique_lock<std::mutex>& lock,
                    std::optional<time_point> deadline) const = 0;
};

// std::chrono::steady_clock, shared by every pacer that is given no clock.
[[nodiscard]] std::shared_ptr<const pacer_clock> steady_pacer_clock();

class pacer {
 public:
  using clock = std::chrono::steady_clock;

  struct settings {
    std::optional<double> speed = 1.0;  // simulated s per wall s; none: "max"
    std::optional<double> fps = 30.0;   // frames per wall s at most; none: no cap
    long window = 4;                    // outstanding frames at most, speed "max"
    long paced_window = 64;             // outstanding frames at most, finite speed
    // Bytes outstanding at most before another frame is handed.
    std::size_t window_bytes = std::size_t{512} << 10;      // speed "max"
    std::size_t paced_window_bytes = std::size_t{2} << 20;  // finite speed
  };
  explicit pacer(settings s, std::shared_ptr<const pacer_clock> time = steady_pacer_clock());

  enum class verdict {
    send,         // stream the sample now
    skip,         // too soon after the last frame (fps): do not stream it
    stopped,      // stop() was called: end the stream
    interrupted,  // interrupt() was called (once per call): end the segment
  };

  // Producer: before the sample at simulated time t (the first call
  // anchors the clock). A last sample is never skipped.
  [[nodiscard]] verdict next(double t, bool last);
  // Producer: a frame of `bytes` was handed to the connection. Connection:
  // n frames holding `bytes` in all were written or dropped.
  void handed(std::size_t bytes = 0);
  void done(long n = 1, std::size_t bytes = 0);

  // Control, from any thread.
  void pause();
  void resume();
  void set_speed(std::optional<double> speed);
  void stop();
  void interrupt();

  [[nodiscard]] bool stopped() const;
  [[nodiscard]] bool paused() const;
  [[nodiscard]] double last_time() const;  // of the last sample let through

 private:
  void reanchor(clock::time_point now);    // with mutex_ held
  [[nodiscard]] bool window_full() const;  // with mutex_ held
  [[nodiscard]] std::optional<clock::time_point> due(double t) const;

  mutable std::mutex mutex_;
  std::condition_variable changed_;
  settings settings_;
  std::shared_ptr<const pacer_clock> time_;
  bool anchored_ = false;
  double sim_anchor_ = 0.0;
  clock::time_point wall_anchor_;
  double last_t_ = 0.0;
  std::optional<clock::time_point> last_sent_;
  long outstanding_ = 0;
  std::size_t outstanding_bytes_ = 0;
  bool paused_ = false;
  bool stopped_ = false;
  bool interrupted_ = false;
};

}  // namespace formation::api::stream
