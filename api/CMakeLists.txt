# formation::api — the HTTP API as a plain function from request to response:
# JSON mapping of the core's types, routing, RFC 9457 problems, and the store
# on SQLite or PostgreSQL (libpq).
find_package(nlohmann_json 3.10 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET GLOBAL libpq)

# The OpenAPI and AsyncAPI documents are files of their own, compiled in as strings.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/openapi.json ${CMAKE_CURRENT_SOURCE_DIR}/asyncapi.json)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/openapi.json OPENAPI_JSON)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/asyncapi.json ASYNCAPI_JSON)
configure_file(src/api_documents.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/api_documents.cpp @ONLY)

add_library(formation_api
  src/http_types.cpp
  src/utf8.cpp
  src/problem.cpp
  src/json_codec.cpp
  src/router.cpp
  src/route_table.cpp
  src/stream_routes.cpp
  src/stream_upgrade.cpp
  src/store.cpp
  src/sqlite_store.cpp
  src/sqlite_store_leases.cpp
  src/sqlite_store_sweeps.cpp
  src/postgres_store.cpp
  src/postgres_store_leases.cpp
  src/postgres_store_sweeps.cpp
  src/transform_json.cpp
  src/responses.cpp
  src/transform_routes.cpp
  src/stabilizer_routes.cpp
  src/stabilizer_json.cpp
  src/formation_json.cpp
  src/formation_routes.cpp
  src/simulation_json.cpp
  src/simulation_routes.cpp
  src/potential_routes.cpp
  src/metrics.cpp
  src/admission.cpp
  src/foxglove_protocol.cpp
  src/foxglove_session.cpp
  src/json_text.cpp
  src/plot_svg.cpp
  src/svg_drawing.cpp
  src/stabilizer_views.cpp
  src/transient_svg.cpp
  src/static_files.cpp
  src/stream_pacer.cpp
  src/stream_protocol.cpp
  src/stream_run.cpp
  src/trajectory_store.cpp
  src/stream_service.cpp
  src/stream_session.cpp
  src/simulation_jobs.cpp
  src/lease_keeper.cpp
  src/sweep_spec.cpp
  src/sweep_aggregate.cpp
  src/sweep_workers.cpp
  src/sweep_routes.cpp
  src/compute_budget.cpp
  src/simulation_runner.cpp
  src/service.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/api_documents.cpp)
add_library(formation::api ALIAS formation_api)
target_include_directories(formation_api PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(formation_api
  PUBLIC formation::core nlohmann_json::nlohmann_json
  PRIVATE formation::project_options formation_fuzz_coverage SQLite::SQLite3 PkgConfig::LIBPQ)
# nlohmann/json.hpp is in every file of this library.
target_precompile_headers(formation_api PRIVATE <nlohmann/json.hpp>)
