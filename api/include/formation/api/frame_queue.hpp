#pragma once
// The bounded send queue of one stream (issue #5's backpressure): at most
// `capacity` frames wait; when a new frame finds the queue full, the oldest
// waiting frame is dropped and counted, so a slow reader gets the newest
// state and memory stays bounded. The next frame taken reports how many were
// dropped before it. Not thread-safe: one per connection, used on its strand.
#include <cstddef>
#include <deque>
#include <optional>
#include <string>

namespace formation::api {

class frame_queue {
 public:
  explicit frame_queue(std::size_t capacity);

  void push(std::string frame);

  struct taken {
    std::string frame;
    long dropped_before = 0;  // frames dropped since the previous take
  };
  [[nodiscard]] std::optional<taken> take();

  [[nodiscard]] std::size_t size() const noexcept { return frames_.size(); }
  [[nodiscard]] long dropped_total() const noexcept { return dropped_total_; }

 private:
  std::size_t capacity_;
  std::deque<std::string> frames_;
  long dropped_since_take_ = 0;
  long dropped_total_ = 0;
};

}  // namespace formation::api
