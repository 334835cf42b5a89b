#pragma once
// RFC 9457 problem details: every error the API answers is one of these, made
// in one place (router.cpp) from the exception that carried it.
#include <nlohmann/json_fwd.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "formation/api/http_types.hpp"

namespace formation::api {

struct field_problem {
  std::string pointer;  // JSON Pointer into the request body, e.g. "/masses/2"
  std::string detail;
};

// Thrown by handlers; turned into application/problem+json by the router.
class api_error : public std::runtime_error {
 public:
  api_error(int status, const std::string& slug, const std::string& title,
            const std::string& detail, std::vector<field_problem> fields = {});
  // The detail: held here, not in std::runtime_error, whose copies share
  // one reference-counted text in libstdc++. A problem copied to another
  // thread (a stream's error, posted to its socket thread) then shares
  // nothing with the exception it was copied from.
  [[nodiscard]] const char* what() const noexcept override { return detail_.c_str(); }
  [[nodiscard]] int status() const noexcept { return status_; }
  [[nodiscard]] const std::string& slug() const noexcept { return slug_; }
  [[nodiscard]] const std::string& title() const noexcept { return title_; }
  [[nodiscard]] const std::vector<field_problem>& fields() const noexcept { return fields_; }
  // Extra response headers (Allow for 405).
  std::vector<std::pair<std::string, std::string>> headers;

 private:
  std::string detail_;
  int status_;
  std::string slug_;
  std::string title_;
  std::vector<field_problem> fields_;
};

// Shorthands for the common classes.
[[nodiscard]] api_error not_found(const std::string& detail);
[[nodiscard]] api_error bad_request(const std::string& detail);
[[nodiscard]] api_error invalid_field(const std::string& pointer, const std::string& detail);

// The problem of the exception being handled (call it in a catch block):
// an api_error as it is, a core precondition_error as a 422 naming its field,
// anything else a 500 that says nothing of the server's insides.
[[nodiscard]] api_error current_problem();

// {"type":"urn:formation:problem:<slug>","title","status","detail"[,"errors"]};
// the catalogue of slugs is in the OpenAPI document. The stream protocols
// carry it as a JSON value.
[[nodiscard]] nlohmann::json problem_document(const api_error& error);
// The same, as an application/problem+json response.
[[nodiscard]] response problem_response(const api_error& error);
// The 500 for a request that no problem could answer (memory exhausted
// while making one): a fixed body, written without a JSON value, with every
// member a Problem has.
[[nodiscard]] response unanswered_response();

// "masses/2" (a core precondition_error's field) → "/masses/2".
[[nodiscard]] std::string json_pointer(const std::string& field_path);

}  // namespace formation::api
