#pragma once
// A pacer clock that moves only when the test moves it, and that tells the
// test where the producer waits: so that pacing tests assert exact due
// times and holds without sleeping.
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>

#include "formation/api/stream_pacer.hpp"

namespace formation::test {

class manual_pacer_clock final : public api::stream::pacer_clock {
 public:
  explicit manual_pacer_clock(time_point start = time_point{} + std::chrono::hours(1))
      : now_(start) {}

  [[nodiscard]] time_point now() const override {
    const std::lock_guard g(mutex_);
    return now_;
  }
  void set(time_point t) {
    const std::lock_guard g(mutex_);
    now_ = t;
  }

  // Counts the wait and its deadline; looks again within a millisecond of
  // real time, so that set() needs no notification of its own.
  void wait(std::condition_variable& changed, std::unique_lock<std::mutex>& lock,
            std::optional<time_point> deadline) const override {
    {
      const std::lock_guard g(mutex_);
      ++waits_;
      last_deadline_ = deadline;
    }
    changed.wait_for(lock, std::chrono::milliseconds(1));
  }

  // Whether a producer waits (has waited since `since` waits) with this
  // deadline (none: held, not timed), within 5 s of real time.
  [[nodiscard]] bool waits_with(std::optional<time_point> deadline, long since = 0) const {
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (std::chrono::steady_clock::now() < give_up) {
      {
        const std::lock_guard g(mutex_);
        if (waits_ > since && last_deadline_ == deadline) return true;
      }
      std::this_thread::yield();
    }
    return false;
  }
  // Moves the clock to the deadline of the next timed wait after `since`
  // waits; false when none comes within 5 s of real time.
  [[nodiscard]] bool advance_to_next_deadline(long since) {
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (std::chrono::steady_clock::now() < give_up) {
      {
        const std::lock_guard g(mutex_);
        if (waits_ > since && last_deadline_) {
          now_ = *last_deadline_;
          return true;
        }
      }
      std::this_thread::yield();
    }
    return false;
  }
  [[nodiscard]] long waits() const {
    const std::lock_guard g(mutex_);
    return waits_;
  }

 private:
  mutable std::mutex mutex_;
  time_point now_;
  mutable long waits_ = 0;
  mutable std::optional<time_point> last_deadline_;
};

}  // namespace formation::test
