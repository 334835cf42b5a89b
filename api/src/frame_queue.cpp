#include "formation/api/frame_queue.hpp"

#include <stdexcept>
#include <utility>

namespace formation::api {

frame_queue::frame_queue(std::size_t capacity) : capacity_(capacity) {
  if (capacity == 0) throw std::invalid_argument("a frame queue needs a capacity of at least 1");
}

void frame_queue::push(std::string frame) {
  if (frames_.size() == capacity_) {
    frames_.pop_front();
    ++dropped_since_take_;
    ++dropped_total_;
  }
  frames_.push_back(std::move(frame));
}

std::optional<frame_queue::taken> frame_queue::take() {
  if (frames_.empty()) return std::nullopt;
  taken out{std::move(frames_.front()), dropped_since_take_};
  frames_.pop_front();
  dropped_since_take_ = 0;
  return out;
}

}  // namespace formation::api
