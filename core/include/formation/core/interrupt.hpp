#pragma once
// Cooperative cancellation of long computations. The core has no clocks:
// a caller that wants a deadline, or a cancel button, gives a predicate that
// says "stop now", and every long loop asks it between units of work (an
// eigen-solve, a step of an elimination, a batch of integrator steps).
// When it says stop the computation throws `interrupted`, leaving nothing
// half-done behind: no partial result is returned.
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>

namespace formation::core {

// Thrown when the caller's predicate asked a computation to stop. Not a
// precondition_error: the input was fine, the caller gave up on it.
class interrupted : public std::runtime_error {
 public:
  explicit interrupted(const std::string& where)
      : std::runtime_error("computation interrupted in " + where) {}
};

class interrupt {
 public:
  using predicate = std::function<bool()>;

  interrupt() = default;  // never fires
  explicit interrupt(predicate stop_requested) : stop_requested_(std::move(stop_requested)) {}

  [[nodiscard]] bool armed() const noexcept { return static_cast<bool>(stop_requested_); }
  [[nodiscard]] bool requested() const { return stop_requested_ && stop_requested_(); }
  // Throws interrupted naming `where` when the predicate says stop.
  void check(const char* where) const {
    if (requested()) throw interrupted(where);
  }
  // For loops whose iterations are cheap: asks only every `stride`-th time.
  void check_every(long iteration, long stride, const char* where) const {
    if (stop_requested_ && iteration % stride == 0) check(where);
  }

 private:
  predicate stop_requested_;
};

}  // namespace formation::core
