#pragma once
// The bounded send queue of one stream (the backpressure): at most
// `capacity` frames wait, and a frame joins only while the waiting ones hold
// fewer than `max_bytes`; when a new frame finds the queue full, the oldest
// waiting frames are dropped and counted until it fits, so a slow reader gets
// the newest state and memory stays bounded (at most max_bytes plus the new
// frame, which is always kept however large). The next frame taken reports
// how many were dropped before it. Not thread-safe: one per connection, used
// on its strand. Frame is what one sample becomes: a text message (the JSON
// protocol) or the binary messages of every subscribed channel (Foxglove).
#include <cstddef>
#include <deque>
#include <limits>
#include <optional>
#include <stdexcept>
#include <utility>

namespace formation::api {

template <class Frame>
class frame_queue {
 public:
  explicit frame_queue(std::size_t capacity,
                       std::size_t max_bytes = std::numeric_limits<std::size_t>::max())
      : capacity_(capacity), max_bytes_(max_bytes) {
    if (capacity == 0 || max_bytes == 0) {
      throw std::invalid_argument("a frame queue needs a capacity of at least 1");
    }
  }

  // What a push dropped to make room (true when it dropped any).
  struct dropped {
    long frames = 0;
    std::size_t bytes = 0;
    explicit operator bool() const noexcept { return frames > 0; }
  };
  // `bytes` is what the frame weighs against max_bytes (its messages' size).
  dropped push(Frame frame, std::size_t bytes = 0) {
    dropped out;
    while (!frames_.empty() && (frames_.size() >= capacity_ || bytes_ >= max_bytes_)) {
      out.bytes += frames_.front().bytes;
      bytes_ -= frames_.front().bytes;
      frames_.pop_front();
      ++out.frames;
    }
    dropped_since_take_ += out.frames;
    dropped_total_ += out.frames;
    frames_.push_back({std::move(frame), bytes});
    bytes_ += bytes;
    return out;
  }

  struct taken {
    Frame frame;
    long dropped_before = 0;  // frames dropped since the previous take
    std::size_t bytes = 0;    // as pushed
  };
  [[nodiscard]] std::optional<taken> take() {
    if (frames_.empty()) return std::nullopt;
    taken out{std::move(frames_.front().frame), dropped_since_take_, frames_.front().bytes};
    bytes_ -= out.bytes;
    frames_.pop_front();
    dropped_since_take_ = 0;
    return out;
  }

  [[nodiscard]] std::size_t size() const noexcept { return frames_.size(); }
  [[nodiscard]] std::size_t bytes() const noexcept { return bytes_; }  // of the waiting frames
  [[nodiscard]] long dropped_total() const noexcept { return dropped_total_; }

 private:
  struct waiting {
    Frame frame;
    std::size_t bytes = 0;
  };
  std::size_t capacity_;
  std::size_t max_bytes_;
  std::deque<waiting> frames_;
  std::size_t bytes_ = 0;
  long dropped_since_take_ = 0;
  long dropped_total_ = 0;
};

}  // namespace formation::api
