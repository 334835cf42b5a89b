#include "formation/api/utf8.hpp"

namespace formation::api {
namespace {

constexpr std::string_view replacement = "\xEF\xBF\xBD";  // U+FFFD
constexpr std::string_view ellipsis = "\xE2\x80\xA6";     // U+2026

// Length of the well-formed sequence at the start of s, or 0 when s starts
// with an ill-formed one; `bad` is then the length of its maximal subpart.
std::size_t sequence_length(std::string_view s, std::size_t& bad) noexcept {
  const auto byte = [&](std::size_t i) { return static_cast<unsigned char>(s[i]); };
  const unsigned char lead = byte(0);
  bad = 1;
  if (lead < 0x80) return 1;
  std::size_t length = 0;
  unsigned char low = 0x80;
  unsigned char high = 0xBF;  // the second byte's range (Unicode Table 3-7)
  if (lead >= 0xC2 && lead <= 0xDF) {
    length = 2;
  } else if (lead >= 0xE0 && lead <= 0xEF) {
    length = 3;
    if (lead == 0xE0) low = 0xA0;   // no overlongs
    if (lead == 0xED) high = 0x9F;  // no surrogates
  } else if (lead >= 0xF0 && lead <= 0xF4) {
    length = 4;
    if (lead == 0xF0) low = 0x90;
    if (lead == 0xF4) high = 0x8F;  // nothing above U+10FFFF
  } else {
    return 0;
  }
  for (std::size_t i = 1; i < length; ++i) {
    if (i >= s.size()) return 0;
    const unsigned char b = byte(i);
    const unsigned char lo = i == 1 ? low : 0x80;
    const unsigned char hi = i == 1 ? high : 0xBF;
    if (b < lo || b > hi) return 0;
    bad = i + 1;
  }
  return length;
}

}  // namespace

bool is_valid_utf8(std::string_view s) noexcept {
  while (!s.empty()) {
    std::size_t bad = 0;
    const std::size_t n = sequence_length(s, bad);
    if (n == 0) return false;
    s.remove_prefix(n);
  }
  return true;
}

std::string printable_utf8(std::string_view s, std::size_t max_bytes) {
  std::string out;
  out.reserve(std::min(s.size(), max_bytes) + ellipsis.size());
  while (!s.empty()) {
    std::size_t bad = 0;
    const std::size_t n = sequence_length(s, bad);
    const bool control =
        n == 1 && (static_cast<unsigned char>(s[0]) < 0x20 || s[0] == 0x7F) && s[0] != '\t';
    const std::string_view piece = n == 0 || control ? replacement : s.substr(0, n);
    if (out.size() + piece.size() > max_bytes) {
      out += ellipsis;
      break;
    }
    out += piece;
    s.remove_prefix(n == 0 ? bad : n);
  }
  return out;
}

}  // namespace formation::api
