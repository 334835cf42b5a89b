#pragma once
// Internal: api/openapi.json, compiled in (see api/CMakeLists.txt).
namespace formation::api::detail {

[[nodiscard]] const char* openapi_document();

}  // namespace formation::api::detail
