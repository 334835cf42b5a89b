#pragma once
// Template part of json_codec.hpp: field<T>().
#include <optional>
#include <type_traits>

#include "formation/api/problem.hpp"

namespace formation::api {
namespace detail {

template <class T>
struct is_optional : std::false_type {};
template <class T>
struct is_optional<std::optional<T>> : std::true_type {};

[[noreturn]] void throw_type_mismatch(const std::string& pointer, const std::string& message);

}  // namespace detail

template <class T>
T field(const json& object, const std::string& key, const std::string& base) {
  const std::string pointer = base + "/" + key;
  const auto found = object.find(key);
  if (found == object.end() || found->is_null()) {
    if constexpr (detail::is_optional<T>::value) {
      return std::nullopt;
    } else {
      throw invalid_field(pointer, "\"" + key + "\" is required");
    }
  }
  try {
    if constexpr (detail::is_optional<T>::value) {
      return found->template get<typename T::value_type>();
    } else {
      return found->template get<T>();
    }
  } catch (const decode_error& e) {
    throw invalid_field(pointer + e.pointer(), e.what());
  } catch (const nlohmann::json::exception& e) {
    detail::throw_type_mismatch(pointer, e.what());
  }
}

}  // namespace formation::api
