#include "formation/api/stream_pacer.hpp"

#include <algorithm>
#include <stdexcept>

namespace formation::api::stream {
namespace {

pacer::clock::duration seconds(double s) {
  return std::chrono::duration_cast<pacer::clock::duration>(std::chrono::duration<double>(s));
}

class steady final : public pacer_clock {
 public:
  [[nodiscard]] time_point now() const override { return std::chrono::steady_clock::now(); }
  void wait(std::condition_variable& changed, std::unique_lock<std::mutex>& lock,
            std::optional<time_point> deadline) const override {
    if (deadline) {
      changed.wait_until(lock, *deadline);
    } else {
      changed.wait(lock);
    }
  }
};

}  // namespace

std::shared_ptr<const pacer_clock> steady_pacer_clock() {
  static const auto shared = std::make_shared<const steady>();
  return shared;
}

pacer::pacer(settings s, std::shared_ptr<const pacer_clock> time)
    : settings_(s), time_(std::move(time)) {
  if (!time_) throw std::invalid_argument("a pacer needs a clock");
  if (s.window < 1 || s.paced_window < 1 || s.window_bytes < 1 || s.paced_window_bytes < 1) {
    throw std::invalid_argument("a stream needs a window of at least one frame");
  }
}

std::optional<pacer::clock::time_point> pacer::due(double t) const {
  if (!settings_.speed) return std::nullopt;
  return wall_anchor_ + seconds((t - sim_anchor_) / *settings_.speed);
}

void pacer::reanchor(clock::time_point now) {
  sim_anchor_ = last_t_;
  wall_anchor_ = now;
}

bool pacer::window_full() const {
  const bool paced = settings_.speed.has_value();
  if (outstanding_ >= (paced ? settings_.paced_window : settings_.window)) return true;
  return outstanding_ > 0 &&
         outstanding_bytes_ >= (paced ? settings_.paced_window_bytes : settings_.window_bytes);
}

pacer::verdict pacer::next(double t, bool last) {
  std::unique_lock lock(mutex_);
  if (!anchored_) {
    anchored_ = true;
    last_t_ = t;
    reanchor(time_->now());
  }
  for (;;) {
    if (stopped_) return verdict::stopped;
    if (interrupted_) {
      interrupted_ = false;
      return verdict::interrupted;
    }
    if (paused_ || window_full()) {
      time_->wait(changed_, lock, std::nullopt);
      continue;
    }
    std::optional<clock::time_point> wake = due(t);
    const bool capped = settings_.fps && last_sent_ && !last;
    const clock::time_point next_frame =
        capped ? *last_sent_ + seconds(1.0 / *settings_.fps) : clock::time_point{};
    // At a finite speed a sample due before the next frame may leave is
    // skipped without waiting for it (a hundredth of a frame's time is
    // allowed, so samples exactly 1/fps apart all go); at speed "max" the
    // cap is waited for.
    if (capped && wake && *wake + seconds(0.01 / *settings_.fps) < next_frame) {
      return verdict::skip;
    }
    if (capped && !wake) wake = next_frame;
    if (wake && time_->now() < *wake) {
      time_->wait(changed_, lock, *wake);
      continue;  // woken early or on time: look again
    }
    last_t_ = t;
    // At a finite speed the cap counts from when the frame was due, so that
    // a late wake-up does not push the next frame out.
    last_sent_ = settings_.speed ? *wake : time_->now();
    return verdict::send;
  }
}

void pacer::handed(std::size_t bytes) {
  const std::lock_guard lock(mutex_);
  ++outstanding_;
  outstanding_bytes_ += bytes;
}

void pacer::done(long n, std::size_t bytes) {
  {
    const std::lock_guard lock(mutex_);
    outstanding_ -= n;
    outstanding_bytes_ -= std::min(bytes, outstanding_bytes_);
  }
  changed_.notify_all();
}

void pacer::pause() {
  {
    const std::lock_guard lock(mutex_);
    if (!paused_) reanchor(time_->now());
    paused_ = true;
  }
  changed_.notify_all();
}

void pacer::resume() {
  {
    const std::lock_guard lock(mutex_);
    if (paused_) reanchor(time_->now());
    paused_ = false;
  }
  changed_.notify_all();
}

void pacer::set_speed(std::optional<double> speed) {
  {
    const std::lock_guard lock(mutex_);
    reanchor(time_->now());
    settings_.speed = speed;
  }
  changed_.notify_all();
}

void pacer::stop() {
  {
    const std::lock_guard lock(mutex_);
    stopped_ = true;
  }
  changed_.notify_all();
}

void pacer::interrupt() {
  {
    const std::lock_guard lock(mutex_);
    interrupted_ = true;
  }
  changed_.notify_all();
}

bool pacer::stopped() const {
  const std::lock_guard lock(mutex_);
  return stopped_;
}

bool pacer::paused() const {
  const std::lock_guard lock(mutex_);
  return paused_;
}

double pacer::last_time() const {
  const std::lock_guard lock(mutex_);
  return last_t_;
}

}  // namespace formation::api::stream
