#pragma once
// The JSON shapes of the core's numbers (one serializer for all of them):
// a complex number is [re, im], and a bare number is accepted as a real
// input; vectors are arrays, matrices arrays of rows. Decoding failures
// carry the JSON Pointer of the offending entry, relative to the value.
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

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
// too, unless T is std::optional.
template <class T>
T field(const json& object, const std::string& key, const std::string& base = "");

// The request body as a JSON object, or a 400.
[[nodiscard]] json parse_object(const std::string& body);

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
