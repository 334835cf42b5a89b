#pragma once
// Internal helpers shared by the route files.
#include <string>

#include "formation/api/http_types.hpp"
#include "formation/api/json_codec.hpp"
#include "formation/api/limits.hpp"
#include "formation/api/problem.hpp"
#include "formation/api/store.hpp"
#include "formation/core/stabilizer.hpp"
#include "formation/core/transform.hpp"

namespace formation::api::detail {

[[nodiscard]] response json_response(int status, const json& body);
// 201 with Location: prefix + "/" + id, and the body with its "id".
[[nodiscard]] response created(const std::string& prefix, const std::string& id, json body);

// A stored document with its id, or a 404 naming the kind.
[[nodiscard]] json load(store& db, const std::string& kind, const std::string& id);

// A listing's ?limit= (bounds.page_size when absent), or a 400 unless it is
// an integer from 1 to limits::max_page_size.
[[nodiscard]] int page_limit(const std::string& query, const limits& bounds);

// GET `path` of a kind: a page of {"id", …summary} items, oldest first, from
// ?after= (an id) and ?limit=, with the URL of the next page.
[[nodiscard]] response listing(store& db, const std::string& kind, const std::string& path,
                               const request& req, const limits& bounds);
// GET of a stored document: its text as stored, with its "id" added, and no
// DOM of it built (a transform of n = 1000 is ~50 MB of text and ten times
// that as a DOM). 404 for an unknown id; a 500 for text that is not an
// object.
[[nodiscard]] response stored_document(store& db, const std::string& kind, const std::string& id);

// 422 with the reason: type proved-impossible, stabilizer-not-found or gamma-too-small.
[[nodiscard]] api_error no_stabilizer_error(const core::no_stabilizer& failure);

struct resolved_transform {
  core::transform transform;
  json spec;
  std::string id;  // empty when inline
};
// body["transform_id"] (a stored transform) or body["transform"] (inline).
[[nodiscard]] resolved_transform resolve_transform(const json& body, store& db,
                                                   const limits& bounds);

}  // namespace formation::api::detail
