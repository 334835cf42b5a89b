#include "formation/api/problem.hpp"

#include <nlohmann/json.hpp>
#include <utility>

#include "formation/api/store.hpp"
#include "formation/api/utf8.hpp"
#include "formation/core/error.hpp"

namespace formation::api {
namespace {

// Details echo what a client sent (ids, query values, headers): they are
// made valid UTF-8 here, once, so that every writer of a problem can encode it.
constexpr std::size_t max_detail_bytes = 4096;

std::vector<field_problem> printable(std::vector<field_problem> fields) {
  for (field_problem& f : fields) {
    f.pointer = printable_utf8(f.pointer, max_detail_bytes);
    f.detail = printable_utf8(f.detail, max_detail_bytes);
  }
  return fields;
}

}  // namespace

api_error::api_error(int status, const std::string& slug, const std::string& title,
                     const std::string& detail, std::vector<field_problem> fields)
    : std::runtime_error(""),
      detail_(printable_utf8(detail, max_detail_bytes)),
      status_(status),
      slug_(printable_utf8(slug, max_detail_bytes)),
      title_(printable_utf8(title, max_detail_bytes)),
      fields_(printable(std::move(fields))) {}

api_error not_found(const std::string& detail) { return {404, "not-found", "Not Found", detail}; }

api_error bad_request(const std::string& detail) {
  return {400, "malformed-request", "Bad Request", detail};
}

api_error invalid_field(const std::string& pointer, const std::string& detail) {
  return {422, "invalid-field", "Invalid field", detail, {{pointer, detail}}};
}

std::string json_pointer(const std::string& field_path) {
  if (field_path.empty()) return "";
  std::string out = "/";
  for (const char c : field_path) {
    // RFC 6901 escapes; '/' separates the core's path segments already
    if (c == '~') {
      out += "~0";
    } else {
      out += c;
    }
  }
  return out;
}

nlohmann::json problem_document(const api_error& error) {
  nlohmann::json body = {{"type", "urn:formation:problem:" + error.slug()},
                         {"title", error.title()},
                         {"status", error.status()},
                         {"detail", error.what()}};
  if (!error.fields().empty()) {
    nlohmann::json fields = nlohmann::json::array();
    for (const field_problem& f : error.fields()) {
      fields.push_back({{"pointer", f.pointer}, {"detail", f.detail}});
    }
    body["errors"] = std::move(fields);
  }
  return body;
}

response problem_response(const api_error& error) {
  const nlohmann::json body = problem_document(error);
  response out;
  out.status = error.status();
  out.content_type = "application/problem+json";
  // Every text above is valid UTF-8 already; `replace` keeps this writer
  // from throwing whatever a caller put in.
  out.body = body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  out.headers = error.headers;
  return out;
}

response unanswered_response() {
  response out;
  out.status = 500;
  out.content_type = "application/problem+json";
  out.body =
      R"({"type":"urn:formation:problem:internal","title":"Internal Server Error","status":500,)"
      R"("detail":"the server could not answer this request; the failure is in its log"})";
  return out;
}

api_error current_problem() {
  try {
    throw;
  } catch (const api_error& e) {
    return e;
  } catch (const store_full& e) {
    return api_error(507, "storage-full", "Insufficient Storage", e.what());
  } catch (const core::precondition_error& e) {
    // The core names the culprit with a path that mirrors the request body.
    return invalid_field(json_pointer(e.field()), e.what());
  } catch (...) {
    return api_error(500, "internal", "Internal Server Error",
                     "the server failed to answer this request");
  }
}

}  // namespace formation::api
