#include "formation/api/json_codec.hpp"

#include <cmath>
#include <vector>

namespace formation::api {
namespace detail {

void throw_type_mismatch(const std::string& pointer, const std::string& message) {
  // nlohmann's "[json.exception.type_error.302] type must be number, but is string"
  const std::size_t close = message.find("] ");
  throw invalid_field(pointer, close == std::string::npos ? message : message.substr(close + 2));
}

void throw_expected(const std::string& pointer, const std::string& expected, const json& got) {
  // A number is short and says what was wrong with it; anything else by its type.
  const char* article = got.is_array() || got.is_object() ? "an " : "a ";
  const std::string shown = got.is_number() ? got.dump() : article + std::string(got.type_name());
  throw invalid_field(pointer, "expected " + expected + ", got " + shown);
}

std::string index_pointer(const std::string& pointer, std::size_t index) {
  std::string out = pointer;
  out += '/';
  out += std::to_string(index);
  return out;
}

}  // namespace detail

json parse_object(std::string_view text, int max_depth, const std::string& what) {
  // nlohmann's parser is iterative; only the DOM it builds could be deep,
  // and the callback sees each array or object start with the number of
  // containers around it, before the value is made.
  const json::parser_callback_t refuse_deep = [max_depth, &what](int depth,
                                                                 json::parse_event_t event, json&) {
    const bool opens =
        event == json::parse_event_t::object_start || event == json::parse_event_t::array_start;
    if (opens && depth >= max_depth) {
      throw bad_request(what + " nests deeper than " + std::to_string(max_depth) + " levels");
    }
    return true;
  };
  json parsed = json::parse(text, refuse_deep, false);
  if (parsed.is_discarded()) throw bad_request(what + " is not valid JSON");
  if (!parsed.is_object()) throw bad_request(what + " must be a JSON object");
  return parsed;
}

std::string pointer_token(std::string_view key) {
  std::string out;
  out.reserve(key.size());
  for (const char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

void allow_only(const json& object, std::initializer_list<std::string_view> known,
                const std::string& base) {
  if (!object.is_object()) return;  // the caller refuses a non-object by its own words
  std::vector<field_problem> unknown;
  for (const auto& item : object.items()) {
    bool listed = false;
    for (const std::string_view k : known) listed = listed || k == item.key();
    if (!listed) unknown.push_back({base + "/" + pointer_token(item.key()), "unknown field"});
  }
  if (unknown.empty()) return;
  std::string detail = unknown.size() == 1 ? "unknown field " : "unknown fields ";
  for (std::size_t i = 0; i < unknown.size() && i < 5; ++i) {
    detail += (i > 0 ? ", " : "") + unknown[i].pointer;
  }
  if (unknown.size() > 5) detail += " and " + std::to_string(unknown.size() - 5) + " more";
  std::string accepted;
  for (const std::string_view k : known)
    accepted += (accepted.empty() ? "" : ", ") + std::string(k);
  detail += " (known here: " + accepted + ")";
  throw api_error(422, "unknown-field", "Unknown field", detail, std::move(unknown));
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
  // The shape is checked before anything is allocated: rows × cols is then
  // at most the number of values the parsed text holds.
  const std::size_t cols = j[0].is_array() ? j[0].size() : 0;
  for (std::size_t r = 0; r < j.size(); ++r) {
    if (!j[r].is_array() || j[r].size() != cols || cols == 0) {
      throw decode_error(child_pointer(r, ""),
                         "every row must be an array of the same, nonzero length");
    }
  }
  m.resize(static_cast<Eigen::Index>(j.size()), static_cast<Eigen::Index>(cols));
  for (std::size_t r = 0; r < j.size(); ++r) {
    for (std::size_t c = 0; c < cols; ++c) {
      try {
        m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = j[r][c].get<fc::complex>();
      } catch (const decode_error& e) {
        throw decode_error(child_pointer(r, child_pointer(c, e.pointer())), e.what());
      }
    }
  }
}

}  // namespace nlohmann
