#pragma once
// formation-cli's number format: six significant digits, no "-0".
#include <cstdio>
#include <string>

namespace formation::cli {

inline std::string format_real(double x) {
  if (x == 0.0) x = 0.0;
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "%.6g", x);
  return buffer;
}

}  // namespace formation::cli
