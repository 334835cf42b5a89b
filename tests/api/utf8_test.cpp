// Client text made printable UTF-8 before it is echoed (api/utf8.hpp),
// checked against hand-written byte sequences from the Unicode standard's
// tables of well-formed UTF-8 (Table 3-7) and its U+FFFD practice (§3.9).
#include "formation/api/utf8.hpp"

#include <gtest/gtest.h>

#include <random>

namespace {

using formation::api::is_valid_utf8;
using formation::api::printable_utf8;

const std::string fffd = "\xEF\xBF\xBD";

TEST(Utf8, WellFormedTextIsKept) {
  const std::string text = "a\xC3\xA9\xE2\x82\xAC\xF0\x9F\x98\x80 tab\tend";  // a é € 😀
  EXPECT_TRUE(is_valid_utf8(text));
  EXPECT_EQ(printable_utf8(text), text);
}

TEST(Utf8, IllFormedSequencesBecomeOneReplacementEach) {
  EXPECT_EQ(printable_utf8("a\xFF"
                           "b"),
            "a" + fffd + "b");
  EXPECT_EQ(printable_utf8("\xC0\xAF"), fffd + fffd);                        // overlong '/'
  EXPECT_EQ(printable_utf8("\xE0\x80\xAF"), fffd + fffd + fffd);             // overlong
  EXPECT_EQ(printable_utf8("\xED\xA0\x80"), fffd + fffd + fffd);             // a surrogate
  EXPECT_EQ(printable_utf8("\xF4\x90\x80\x80"), fffd + fffd + fffd + fffd);  // > U+10FFFF
  EXPECT_EQ(printable_utf8("\xE2\x82"), fffd);  // truncated: one subpart
  EXPECT_EQ(printable_utf8("\xE2\x82x"), fffd + "x");
  EXPECT_EQ(printable_utf8("\xF0\x9F\x98"), fffd);
  for (const char* bad : {"\xFF", "\xC0\xAF", "\xED\xA0\x80", "\xE2\x82", "\x80"}) {
    EXPECT_FALSE(is_valid_utf8(bad)) << bad;
  }
}

TEST(Utf8, ControlCharactersAreReplaced) {
  EXPECT_EQ(printable_utf8(std::string("a\nb\r\0c\x7F", 7)),
            "a" + fffd + "b" + fffd + fffd + "c" + fffd);
}

TEST(Utf8, LongTextIsCutAtACharacterBoundary) {
  const std::string euros(100 * 3, 'x');
  std::string many;
  for (int i = 0; i < 100; ++i) many += "\xE2\x82\xAC";
  const std::string cut = printable_utf8(many, 10);
  EXPECT_TRUE(is_valid_utf8(cut));
  EXPECT_EQ(cut, "\xE2\x82\xAC\xE2\x82\xAC\xE2\x82\xAC\xE2\x80\xA6");  // three €, then …
  EXPECT_EQ(printable_utf8(euros, 1000), euros);
}

// Property: whatever the bytes, the result is well-formed and bounded.
TEST(Utf8, RandomBytesAlwaysGiveValidBoundedText) {
  std::mt19937 random(20261215);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_int_distribution<int> length(0, 64);
  for (int trial = 0; trial < 5000; ++trial) {
    std::string s(static_cast<std::size_t>(length(random)), '\0');
    for (char& c : s) c = static_cast<char>(byte(random));
    const std::string out = printable_utf8(s, 40);
    ASSERT_TRUE(is_valid_utf8(out)) << trial;
    ASSERT_LE(out.size(), 40U + 3U) << trial;
  }
}

}  // namespace
