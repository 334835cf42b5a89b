#pragma once
// Typed precondition errors of the core library.
#include <stdexcept>
#include <string>

namespace formation::core {

// Thrown when a caller breaks a documented precondition: a matrix that is not
// square, a non-finite entry, a singular transform, a zero weight, ...
// `field()` names the offending argument as a '/'-separated path relative to
// the call ("matrix", "masses/2", "weights/0"), so that a caller with a
// richer input format (the API's JSON) can point at the culprit.
// "No solution exists" is never reported this way: see stabilizer.hpp.
class precondition_error : public std::invalid_argument {
 public:
  precondition_error(std::string field, const std::string& message);
  [[nodiscard]] const std::string& field() const noexcept { return field_; }

 private:
  std::string field_;
};

}  // namespace formation::core
