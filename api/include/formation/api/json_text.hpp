#pragma once
// JSON text written straight into a string, for the two outputs that are
// too big or too frequent for a DOM: stream frames (thousands a second) and
// stored trajectories (up to max_samples × n complex numbers, which as
// nlohmann::json nodes would take about ten times their text). Same format
// as the DOM serializers (json_codec): a complex number is [re, im], a
// non-finite number is null, a double always has a '.' or an exponent.
// Numbers are the shortest text that reads back to the same double.
#include <string>

#include "formation/core/linalg.hpp"

namespace formation::api::text {

void append_number(std::string& out, double value);
void append_integer(std::string& out, long value);
void append_complex_vector(std::string& out, const core::cvector& v);  // [[re,im],…]

}  // namespace formation::api::text
