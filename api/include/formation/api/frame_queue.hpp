#pragma once
// The bounded send queue of one stream (issue #5's backpressure): at most
// `capacity` frames wait; when a new frame finds the queue full, the oldest
// waiting frame is dropped and counted, so a slow reader gets the newest
// state and memory stays bounded. The next frame taken reports how many were
// dropped before it. Not thread-safe: one per connection, used on its strand.
// Frame is what one sample becomes: a text message (the JSON protocol) or
// the binary messages of every subscribed channel (Foxglove).
#include <cstddef>
#include <deque>
#include <optional>
#include <stdexcept>
#include <utility>

namespace formation::api {

template <class Frame>
class frame_queue {
 public:
  explicit frame_queue(std::size_t capacity) : capacity_(capacity) {
    if (capacity == 0) throw std::invalid_argument("a frame queue needs a capacity of at least 1");
  }

  // true when a waiting frame was dropped to make room
  bool push(Frame frame) {
    const bool full = frames_.size() == capacity_;
    if (full) {
      frames_.pop_front();
      ++dropped_since_take_;
      ++dropped_total_;
    }
    frames_.push_back(std::move(frame));
    return full;
  }

  struct taken {
    Frame frame;
    long dropped_before = 0;  // frames dropped since the previous take
  };
  [[nodiscard]] std::optional<taken> take() {
    if (frames_.empty()) return std::nullopt;
    taken out{std::move(frames_.front()), dropped_since_take_};
    frames_.pop_front();
    dropped_since_take_ = 0;
    return out;
  }

  [[nodiscard]] std::size_t size() const noexcept { return frames_.size(); }
  [[nodiscard]] long dropped_total() const noexcept { return dropped_total_; }

 private:
  std::size_t capacity_;
  std::deque<Frame> frames_;
  long dropped_since_take_ = 0;
  long dropped_total_ = 0;
};

}  // namespace formation::api
