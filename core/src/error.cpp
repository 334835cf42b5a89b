#include "formation/core/error.hpp"

#include <utility>

namespace formation::core {

precondition_error::precondition_error(std::string field, const std::string& message)
    : std::invalid_argument(message), field_(std::move(field)) {}

}  // namespace formation::core
