#include "responses.hpp"

#include "formation/api/transform_json.hpp"

namespace formation::api::detail {

api_error no_stabilizer_error(const core::no_stabilizer& failure) {
  switch (failure.kind) {
    case core::failure_kind::proved_impossible:
      return {422, "proved-impossible", "No stabilizer exists", failure.reason};
    case core::failure_kind::gamma_too_small:
      // Only a γ the caller gave can be too small: it is the field at fault.
      return {
          422, "gamma-too-small", "Gamma too small", failure.reason, {{"/gamma", failure.reason}}};
    case core::failure_kind::not_found:
      break;
  }
  return {422, "stabilizer-not-found", "No stabilizer found", failure.reason};
}

response json_response(int status, const json& body) {
  response out;
  out.status = status;
  out.body = body.dump();
  return out;
}

response created(const std::string& prefix, const std::string& id, json body) {
  body["id"] = id;
  response out = json_response(201, body);
  out.headers.emplace_back("Location", prefix + "/" + id);
  return out;
}

json load(store& db, const std::string& kind, const std::string& id) {
  std::optional<json> doc = db.get(kind, id);
  if (!doc) throw not_found("no " + kind.substr(0, kind.size() - 1) + " with id \"" + id + "\"");
  (*doc)["id"] = id;
  return *doc;
}

int page_limit(const std::string& query, const limits& bounds) {
  const std::optional<std::string> text = query_parameter(query, "limit");
  if (!text) return bounds.page_size;
  int limit = 0;
  try {
    std::size_t used = 0;
    limit = std::stoi(*text, &used);
    if (used != text->size()) throw std::invalid_argument("trailing characters");
  } catch (const std::exception&) {
    throw api_error(400, "malformed-request", "Bad Request",
                    "limit must be an integer, got \"" + *text + "\"");
  }
  if (limit < 1 || limit > limits::max_page_size) {
    throw api_error(400, "malformed-request", "Bad Request",
                    "limit must be between 1 and " + std::to_string(limits::max_page_size));
  }
  return limit;
}

response listing(store& db, const std::string& kind, const std::string& path, const request& req,
                 const limits& bounds) {
  const std::string query = split(req.target).query;
  const int limit = page_limit(query, bounds);
  const store::page page = db.list(kind, limit, query_parameter(query, "after").value_or(""));
  json items = json::array();
  for (const auto& [id, summary] : page.items) {
    json item = {{"id", id}};
    item.update(summary);
    items.push_back(std::move(item));
  }
  json body = {{"items", std::move(items)}};
  if (page.next) body["next"] = path + "?limit=" + std::to_string(limit) + "&after=" + *page.next;
  return json_response(200, body);
}

response stored_document(store& db, const std::string& kind, const std::string& id) {
  std::optional<std::string> text = db.get_text(kind, id);
  if (!text) throw not_found("no " + kind.substr(0, kind.size() - 1) + " with id \"" + id + "\"");
  const bool object = text->size() >= 2 && text->front() == '{' && json::accept(*text);
  if (!object) throw std::runtime_error("the stored " + kind + " " + id + " cannot be read");
  response out;
  const std::string head = "{\"id\":" + json(id).dump() + (text->size() > 2 ? "," : "");
  out.body.reserve(head.size() + text->size() - 1);
  out.body = head;
  out.body.append(*text, 1);
  return out;
}

resolved_transform resolve_transform(const json& body, store& db, const limits& bounds) {
  const auto id = field<std::optional<std::string>>(body, "transform_id");
  const bool inline_given = body.contains("transform") && !body["transform"].is_null();
  if (id && inline_given) {
    throw invalid_field("/transform", "give either \"transform_id\" or \"transform\", not both");
  }
  if (id) {
    const std::optional<json> doc = db.get("transforms", *id);
    if (!doc) throw invalid_field("/transform_id", "no transform with id \"" + *id + "\"");
    return {transform_from_spec(doc->at("spec"), bounds, "/transform"), doc->at("spec"), *id};
  }
  if (!inline_given) {
    throw invalid_field("/transform", "\"transform_id\" or \"transform\" is required");
  }
  return {transform_from_spec(body["transform"], bounds, "/transform"), body["transform"], ""};
}

}  // namespace formation::api::detail
