#pragma once
// Internal: the API's two descriptions, compiled in (see api/CMakeLists.txt):
// api/openapi.json (the REST routes) and api/asyncapi.json (the WebSocket
// upgrades and their protocols).
namespace formation::api::detail {

[[nodiscard]] const char* openapi_document();
[[nodiscard]] const char* asyncapi_document();

}  // namespace formation::api::detail
