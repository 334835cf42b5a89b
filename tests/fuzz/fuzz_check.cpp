#include "fuzz_check.hpp"

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <nlohmann/json.hpp>

#include "formation/api/problem.hpp"

namespace formation::fuzz {
namespace {

bool has_control_break(const std::string& s) {
  return s.find_first_of(std::string("\r\n\0", 3)) != std::string::npos;
}

void check_problem_body(const api::response& r) {
  if (r.content_type != "application/problem+json") {
    finding("status " + std::to_string(r.status) + " with content type \"" + r.content_type +
            "\", not a problem");
  }
  // Parsing an invalid document throws, which is a finding too.
  nlohmann::json body;
  try {
    body = nlohmann::json::parse(r.body);
  } catch (const std::exception& e) {
    finding(std::string("problem body is not JSON: ") + e.what());
  }
  if (!body.is_object()) finding("problem body is not an object: " + r.body);
  const auto status = body.find("status");
  if (status == body.end() || !status->is_number_integer() || *status != r.status) {
    finding("problem \"status\" differs from the response's " + std::to_string(r.status) + ": " +
            r.body);
  }
  for (const char* key : {"type", "title"}) {
    const auto v = body.find(key);
    if (v == body.end() || !v->is_string()) {
      finding(std::string("problem without a string \"") + key + "\": " + r.body);
    }
  }
}

}  // namespace

void finding(const std::string& what) {
  std::fprintf(stderr, "fuzz finding: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

void check_response(const api::response& r) {
  if (r.status < 100 || r.status > 599) finding("status " + std::to_string(r.status));
  if (r.status == 500) finding("500: " + r.body);
  if (has_control_break(r.content_type)) finding("CR/LF/NUL in the content type");
  for (const auto& [name, value] : r.headers) {
    if (has_control_break(name) || has_control_break(value)) {
      finding("CR/LF/NUL in header " + name);
    }
  }
  if (r.status >= 400) check_problem_body(r);
}

void check_current_problem() {
  const api::api_error problem = api::current_problem();
  if (problem.status() == 500) {
    std::string cause = "unknown";
    try {
      throw;
    } catch (const std::exception& e) {
      cause = std::string(typeid(e).name()) + ": " + e.what();
    } catch (...) {
    }
    finding("an exception the router answers with 500: " + cause);
  }
  api::response r;
  try {
    r = api::problem_response(problem);
  } catch (const std::exception& e) {
    finding(std::string("writing the problem threw (the server terminates): ") + e.what());
  }
  check_response(r);
}

}  // namespace formation::fuzz
