#pragma once
// Template part of json_codec.hpp: field<T>() and its strict decoding.
#include <cmath>
#include <limits>
#include <optional>
#include <type_traits>
#include <vector>

#include "formation/api/problem.hpp"

namespace formation::api {
namespace detail {

template <class T>
struct is_optional : std::false_type {};
template <class T>
struct is_optional<std::optional<T>> : std::true_type {};

template <class T>
struct is_vector : std::false_type {};
template <class T>
struct is_vector<std::vector<T>> : std::true_type {};

[[noreturn]] void throw_type_mismatch(const std::string& pointer, const std::string& message);

// "expected …, got a string" (the value's type, never the value itself).
[[noreturn]] void throw_expected(const std::string& pointer, const std::string& expected,
                                 const json& got);

// "/" + index appended to pointer.
[[nodiscard]] std::string index_pointer(const std::string& pointer, std::size_t index);

// An integer of type T: a JSON integer, or a float with no fractional part
// (6.0, as JSON Schema's "integer"), within T's range.
template <class T>
T integer_of(const json& j, const std::string& pointer) {
  using num = std::numeric_limits<T>;
  // T's range as doubles, [low, high): both are powers of two, exact.
  const double high = std::ldexp(1.0, num::digits);
  const double low = num::is_signed ? -high : 0.0;
  std::string range = "an integer in [";  // appended in place: GCC 12 misreads the + chain
  range += std::to_string(num::min());
  range += ", ";
  range += std::to_string(num::max());
  range += "]";
  if (j.is_number_unsigned()) {
    const auto v = j.get<std::uint64_t>();
    if (v > static_cast<std::uint64_t>(num::max())) throw_expected(pointer, range, j);
    return static_cast<T>(v);
  }
  if (j.is_number_integer()) {  // negative: the parser keeps the others unsigned
    const auto v = j.get<std::int64_t>();
    if constexpr (num::is_signed) {
      if (v < static_cast<std::int64_t>(num::min()) || v > static_cast<std::int64_t>(num::max())) {
        throw_expected(pointer, range, j);
      }
      return static_cast<T>(v);
    } else {
      if (v < 0) throw_expected(pointer, range, j);
      return static_cast<T>(v);
    }
  }
  if (j.is_number_float()) {
    const double v = j.get<double>();
    if (!std::isfinite(v) || v != std::trunc(v)) throw_expected(pointer, "an integer", j);
    if (!(v >= low && v < high)) throw_expected(pointer, range, j);
    return static_cast<T>(v);
  }
  throw_expected(pointer, "an integer", j);
}

// j as T, refusing what nlohmann's get<T> would convert silently (true as
// 1, 6.7 as 6, a number as a bool); other types decode with get<T>, their
// decode_error's pointer appended to `pointer`.
template <class T>
T strict_get(const json& j, const std::string& pointer) {
  if constexpr (std::is_same_v<T, bool>) {
    if (!j.is_boolean()) throw_expected(pointer, "true or false", j);
    return j.get<bool>();
  } else if constexpr (std::is_integral_v<T>) {
    return integer_of<T>(j, pointer);
  } else if constexpr (std::is_floating_point_v<T>) {
    if (!j.is_number()) throw_expected(pointer, "a number", j);
    const auto v = j.get<T>();
    if (!std::isfinite(v)) throw_expected(pointer, "a finite number", j);
    return v;
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!j.is_string()) throw_expected(pointer, "a string", j);
    return j.get<std::string>();
  } else if constexpr (is_vector<T>::value) {
    if (!j.is_array()) throw_expected(pointer, "an array", j);
    T out;
    out.reserve(j.size());
    for (std::size_t i = 0; i < j.size(); ++i) {
      out.push_back(strict_get<typename T::value_type>(j[i], index_pointer(pointer, i)));
    }
    return out;
  } else {
    try {
      return j.template get<T>();
    } catch (const decode_error& e) {
      throw invalid_field(pointer + e.pointer(), e.what());
    } catch (const nlohmann::json::exception& e) {
      throw_type_mismatch(pointer, e.what());
    }
  }
}

}  // namespace detail

template <class T>
T field(const json& object, const std::string& key, const std::string& base) {
  const std::string pointer = base + "/" + pointer_token(key);
  const auto found = object.find(key);
  if (found == object.end() || found->is_null()) {
    if constexpr (detail::is_optional<T>::value) {
      return std::nullopt;
    } else {
      throw invalid_field(pointer, "\"" + key + "\" is required");
    }
  }
  if constexpr (detail::is_optional<T>::value) {
    return detail::strict_get<typename T::value_type>(*found, pointer);
  } else {
    return detail::strict_get<T>(*found, pointer);
  }
}

}  // namespace formation::api
