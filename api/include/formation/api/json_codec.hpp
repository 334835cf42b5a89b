#pragma once
// The JSON shapes of the core's numbers (one serializer for all of them):
// a complex number is [re, im], and a bare number is accepted as a real
// input; vectors are arrays, matrices arrays of rows. Decoding failures
// carry the JSON Pointer of the offending entry, relative to the value.
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>

#include "formation/core/linalg.hpp"

namespace formation::api {

// Thrown by from_json: `pointer` is relative to the value being decoded
// ("" for the value itself, "/2/1" for row 2, column 1 of a matrix).
class decode_error : public std::runtime_error {
 public:
  decode_error(std::string pointer, const std::string& message)
      : std::runtime_error(message), pointer_(std::move(pointer)) {}
  [[nodiscard]] const std::string& pointer() const noexcept { return pointer_; }

 private:
  std::string pointer_;
};

using json = nlohmann::json;

// object[key] decoded as T, or an api_error 422 naming base + "/" + key and
// the entry inside it (api_error is in problem.hpp). A missing key is a 422
// too, unless T is std::optional. Nothing is converted silently: a bool
// takes only true or false, a string only a string, a floating-point T a
// finite number, an integral T a number with no fractional part (6 or 6.0,
// not 6.7 nor true) within T's range; std::vector<T> applies this to each
// entry.
template <class T>
T field(const json& object, const std::string& key, const std::string& base = "");

// Client JSON text (a request body, a stream message) as a JSON object, or a
// 400. Arrays and objects nested deeper than max_depth (the top level is
// depth 1) are refused while parsing, before any deeper value exists, so
// that nothing recursive ever runs over hostile nesting. `what` names the
// text in the problem: "the request body nests deeper than 64 levels".
[[nodiscard]] json parse_object(std::string_view text, int max_depth,
                                const std::string& what = "the request body");

// The keys `object` may carry. Any other key is a 422 "unknown-field" whose
// errors[] has one JSON Pointer (base + "/" + key) for each unknown key, so
// that stored documents hold only fields the server read.
void allow_only(const json& object, std::initializer_list<std::string_view> known,
                const std::string& base = "");

// A JSON Pointer's reference token for key (RFC 6901: "~" → "~0", "/" → "~1").
[[nodiscard]] std::string pointer_token(std::string_view key);

}  // namespace formation::api

namespace nlohmann {

template <>
struct adl_serializer<formation::core::complex> {
  static void to_json(json& j, const formation::core::complex& z);
  static void from_json(const json& j, formation::core::complex& z);
};

template <>
struct adl_serializer<formation::core::cvector> {
  static void to_json(json& j, const formation::core::cvector& v);
  static void from_json(const json& j, formation::core::cvector& v);
};

template <>
struct adl_serializer<formation::core::cmatrix> {
  static void to_json(json& j, const formation::core::cmatrix& m);
  static void from_json(const json& j, formation::core::cmatrix& m);
};

}  // namespace nlohmann

#include "formation/api/json_codec_impl.hpp"
