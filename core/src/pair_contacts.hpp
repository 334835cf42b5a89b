#pragma once
// Contact counting for the simulation summary: a pair that comes within a
// radius counts once, until it separates again (internal to simulate()).
#include <algorithm>
#include <cstdint>
#include <vector>

namespace formation::core::detail {

class contact_counter {
 public:
  explicit contact_counter(double radius, bool inclusive)
      : radius2_(radius * radius), inclusive_(inclusive) {}

  void begin() { current_.clear(); }
  void add(int i, int j, double d2) {
    if (inclusive_ ? d2 <= radius2_ : d2 < radius2_) {
      const auto [a, b] = std::minmax(i, j);
      current_.push_back(static_cast<std::uint64_t>(a) << 32 | static_cast<std::uint32_t>(b));
    }
  }
  // The pairs added since begin() become the state; returns how many of them
  // were not in contact at the previous commit.
  long commit() {
    std::sort(current_.begin(), current_.end());
    long fresh = 0;
    auto old = previous_.begin();
    for (const std::uint64_t key : current_) {
      while (old != previous_.end() && *old < key) ++old;
      if (old == previous_.end() || *old != key) ++fresh;
    }
    previous_.swap(current_);
    return fresh;
  }

 private:
  double radius2_;
  bool inclusive_;
  std::vector<std::uint64_t> current_;
  std::vector<std::uint64_t> previous_;
};

}  // namespace formation::core::detail
