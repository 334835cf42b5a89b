#include "formation/api/json_text.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <string_view>

namespace formation::api::text {

void append_number(std::string& out, double value) {
  if (!std::isfinite(value)) {
    out += "null";
    return;
  }
  std::array<char, 32> buffer{};
  const auto [end, ec] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  (void)ec;  // 32 characters hold any double's shortest form
  const std::string_view written(buffer.data(), static_cast<std::size_t>(end - buffer.data()));
  out += written;
  // 2 → 2.0, as nlohmann writes it: readers keep it a floating-point number
  if (written.find_first_of(".e") == std::string_view::npos) out += ".0";
}

void append_integer(std::string& out, long value) {
  std::array<char, 24> buffer{};
  const auto [end, ec] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  (void)ec;
  out.append(buffer.data(), end);
}

void append_complex_vector(std::string& out, const core::cvector& v) {
  out += '[';
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (i > 0) out += ',';
    out += '[';
    append_number(out, v(i).real());
    out += ',';
    append_number(out, v(i).imag());
    out += ']';
  }
  out += ']';
}

}  // namespace formation::api::text
