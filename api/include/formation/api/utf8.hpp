#pragma once
// Text that came from a client (a path, a query value, a header) is echoed
// into problem details and logs only as valid UTF-8: a JSON encoder refuses
// anything else, and a problem that cannot be written is a crash.
#include <cstddef>
#include <string>
#include <string_view>

namespace formation::api {

// s with every ill-formed sequence replaced by U+FFFD (one per maximal
// ill-formed subpart, as the Unicode standard recommends), control
// characters other than tab replaced by U+FFFD too, and the result cut at a
// character boundary to at most max_bytes (an ellipsis marks the cut).
[[nodiscard]] std::string printable_utf8(std::string_view s, std::size_t max_bytes = 512);

// Whether s is well-formed UTF-8 (RFC 3629: no overlongs, no surrogates,
// nothing above U+10FFFF).
[[nodiscard]] bool is_valid_utf8(std::string_view s) noexcept;

}  // namespace formation::api
