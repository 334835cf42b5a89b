// The text writer of frames and trajectories against the DOM serializer of
// json_codec: the same JSON, read back to the same doubles (property test
// over random numbers of every magnitude, fixed seed).
#include "formation/api/json_text.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "formation/api/json_codec.hpp"
#include "formation/api/simulation_json.hpp"

namespace {

using namespace formation;
using nlohmann::json;

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

std::string number_text(double v) {
  std::string out;
  api::text::append_number(out, v);
  return out;
}

TEST(JsonText, RandomDoublesOfEveryMagnitudeReadBackExactly) {
  std::mt19937_64 rng(20261213);
  std::uniform_int_distribution<std::uint64_t> bits;
  int finite = 0;
  for (int k = 0; k < 20000; ++k) {
    const std::uint64_t b = bits(rng);
    double v = 0.0;
    std::memcpy(&v, &b, sizeof v);
    const json back = json::parse(number_text(v));
    if (!std::isfinite(v)) {
      EXPECT_TRUE(back.is_null()) << number_text(v);
      continue;
    }
    ++finite;
    ASSERT_TRUE(back.is_number_float()) << number_text(v);
    ASSERT_TRUE(same_bits(back.get<double>(), v)) << number_text(v) << " read as " << back.dump();
  }
  EXPECT_GT(finite, 19000);
}

TEST(JsonText, EdgeCases) {
  EXPECT_EQ(number_text(2.0), "2.0");  // stays a floating-point number
  EXPECT_EQ(number_text(0.0), "0.0");
  EXPECT_EQ(number_text(-0.0), "-0.0");
  EXPECT_EQ(number_text(0.1), "0.1");
  EXPECT_EQ(number_text(1e300), "1e+300");
  EXPECT_EQ(number_text(std::numeric_limits<double>::quiet_NaN()), "null");
  EXPECT_EQ(number_text(-std::numeric_limits<double>::infinity()), "null");
  EXPECT_TRUE(
      same_bits(json::parse(number_text(std::numeric_limits<double>::denorm_min())).get<double>(),
                std::numeric_limits<double>::denorm_min()));
  std::string out;
  api::text::append_integer(out, -42);
  EXPECT_EQ(out, "-42");
}

TEST(JsonText, ComplexVectorsAsTheDomWritesThem) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal(0.0, 1e3);
  for (int k = 0; k < 200; ++k) {
    core::cvector v(k % 17);
    for (Eigen::Index i = 0; i < v.size(); ++i) v(i) = {normal(rng), normal(rng)};
    std::string text;
    api::text::append_complex_vector(text, v);
    EXPECT_EQ(json::parse(text), json(v));
  }
  core::cvector odd(2);
  odd << core::complex{std::nan(""), 1.0},
      core::complex{0.0, -std::numeric_limits<double>::infinity()};
  std::string text;
  api::text::append_complex_vector(text, odd);
  EXPECT_EQ(text, "[[null,1.0],[0.0,null]]");
}

}  // namespace
