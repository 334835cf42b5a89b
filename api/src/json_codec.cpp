#include "formation/api/json_codec.hpp"

#include <cmath>

namespace formation::api {
namespace detail {

void throw_type_mismatch(const std::string& pointer, const std::string& message) {
  // nlohmann's "[json.exception.type_error.302] type must be number, but is string"
  const std::size_t close = message.find("] ");
  throw invalid_field(pointer, close == std::string::npos ? message : message.substr(close + 2));
}

}  // namespace detail

json parse_object(const std::string& body) {
  json parsed = json::parse(body, nullptr, false);
  if (parsed.is_discarded()) throw bad_request("the request body is not valid JSON");
  if (!parsed.is_object()) throw bad_request("the request body must be a JSON object");
  return parsed;
}

}  // namespace formation::api

namespace nlohmann {

using formation::api::decode_error;
namespace fc = formation::core;

namespace {

// "/index" + rest, built by appending (GCC 12 at -O3 warns falsely about
// chained operator+ on strings here, -Wstringop-overflow).
std::string child_pointer(std::size_t index, const std::string& rest) {
  std::string out = "/";
  out.append(std::to_string(index));
  out.append(rest);
  return out;
}

}  // namespace

void adl_serializer<fc::complex>::to_json(json& j, const fc::complex& z) {
  j = json::array({z.real(), z.imag()});
}

void adl_serializer<fc::complex>::from_json(const json& j, fc::complex& z) {
  auto finite = [](const json& v) { return v.is_number() && std::isfinite(v.get<double>()); };
  if (finite(j)) {
    z = {j.get<double>(), 0.0};
    return;
  }
  if (j.is_array() && j.size() == 2 && finite(j[0]) && finite(j[1])) {
    z = {j[0].get<double>(), j[1].get<double>()};
    return;
  }
  throw decode_error("", "a complex number is a finite number or [re, im]");
}

void adl_serializer<fc::cvector>::to_json(json& j, const fc::cvector& v) {
  j = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) j.push_back(v(i));
}

void adl_serializer<fc::cvector>::from_json(const json& j, fc::cvector& v) {
  if (!j.is_array()) throw decode_error("", "expected an array of complex numbers");
  v.resize(static_cast<Eigen::Index>(j.size()));
  for (std::size_t i = 0; i < j.size(); ++i) {
    try {
      v(static_cast<Eigen::Index>(i)) = j[i].get<fc::complex>();
    } catch (const decode_error& e) {
      throw decode_error(child_pointer(i, e.pointer()), e.what());
    }
  }
}

void adl_serializer<fc::cmatrix>::to_json(json& j, const fc::cmatrix& m) {
  j = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    j.push_back(std::move(row));
  }
}

void adl_serializer<fc::cmatrix>::from_json(const json& j, fc::cmatrix& m) {
  if (!j.is_array() || j.empty()) throw decode_error("", "expected a non-empty array of rows");
  const std::size_t cols = j[0].is_array() ? j[0].size() : 0;
  m.resize(static_cast<Eigen::Index>(j.size()), static_cast<Eigen::Index>(cols));
  for (std::size_t r = 0; r < j.size(); ++r) {
    const std::string row_pointer = child_pointer(r, "");
    if (!j[r].is_array() || j[r].size() != cols || cols == 0) {
      throw decode_error(row_pointer, "every row must be an array of the same, nonzero length");
    }
    for (std::size_t c = 0; c < cols; ++c) {
      try {
        m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = j[r][c].get<fc::complex>();
      } catch (const decode_error& e) {
        throw decode_error(row_pointer + child_pointer(c, e.pointer()), e.what());
      }
    }
  }
}

}  // namespace nlohmann
