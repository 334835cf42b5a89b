# formation_core_tests: the GoogleTest suite of formation::core.
find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(formation_core_tests
  core/matrix_near_test.cpp
  core/transform_test.cpp
  core/transform_analysis_test.cpp
  core/verification_test.cpp
  core/double_integrator_test.cpp
  core/stabilizer_test.cpp
  core/time_function_test.cpp
  core/formation_test.cpp
  core/neighbour_grid_test.cpp
  core/potential_test.cpp
  core/dynamics_test.cpp
  core/simulation_test.cpp
  core/swap_test.cpp
  core/pairing_test.cpp
  core/interrupt_test.cpp
  core/quality_test.cpp
  core/stabilizer_design_test.cpp
  core/objectives_test.cpp
  core/eigenvalue_assignment_test.cpp
  core/arrowhead_test.cpp
  core/level_candidate_test.cpp
  core/component_search_test.cpp
  core/eigen_kernels_test.cpp
  core/spectrum_test.cpp
  support/test_support.cpp)
# core/src: the tests of internal headers (arrowhead.hpp, eigen_kernels.hpp, greedy_builder.hpp,
# level_candidate.hpp, component_search.hpp).
target_include_directories(formation_core_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                           ${PROJECT_SOURCE_DIR}/core/src)
target_link_libraries(formation_core_tests
  PRIVATE formation::core formation::project_options GTest::gtest_main)

# Eigen and GoogleTest headers dominate the compile time of every test file.
target_precompile_headers(formation_core_tests PRIVATE <gtest/gtest.h> <Eigen/Dense>)

# Six sweeps (every n up to 64, 400 random transforms, long independent
# integrations) run in the Release tree only: under ASan each takes 40-85 s,
# ten to thirty times its Release time, and the functions they check run
# under ASan in the tests beside them.
set(core_sweeps
  StabilizeSingle.JacobiUnitMassesUpTo64AreRealVerifiedAndKeepMargin
  StabilizeSingle.JacobiRandomMassesUpTo64AreRealAndVerified
  StabilizeSingle.RandomGaussianTransformsAreAllStabilized
  ObjectivesTransient.PeakOfADenseSweepIsLowerAfterOptimisation
  ObjectivesLq.CostMatchesRk4Integration
  QualitySingle.DelayMarginSeparatesDecayFromGrowth)
list(JOIN core_sweeps ":" core_sweeps_filter)
gtest_discover_tests(formation_core_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-${core_sweeps_filter}")
gtest_discover_tests(formation_core_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "${core_sweeps_filter}"
                     PROPERTIES LABELS release_only)

# formation_api_tests: the HTTP API without sockets (router, JSON, store).
add_executable(formation_api_tests
  api/json_codec_test.cpp
  api/json_input_test.cpp
  api/router_test.cpp
  api/problem_test.cpp
  api/sqlite_store_test.cpp
  api/transforms_api_test.cpp
  api/stabilizers_api_test.cpp
  api/stabilizer_design_api_test.cpp
  api/stabilizer_views_api_test.cpp
  api/formations_api_test.cpp
  api/simulations_api_test.cpp
  api/run_leases_api_test.cpp
  api/sweep_spec_test.cpp
  api/sweep_aggregate_test.cpp
  api/sweeps_api_test.cpp
  api/metrics_test.cpp
  api/openapi_test.cpp
  api/frame_queue_test.cpp
  api/stream_protocol_test.cpp
  api/stream_upgrade_test.cpp
  api/stream_session_test.cpp
  api/foxglove_session_test.cpp
  api/simulation_jobs_test.cpp
  api/stream_pacer_test.cpp
  api/json_text_test.cpp
  api/trajectory_store_test.cpp
  api/foxglove_protocol_test.cpp
  api/stream_run_test.cpp
  api/plot_svg_test.cpp
  api/static_files_test.cpp
  api/utf8_test.cpp
  api/compute_budget_test.cpp
  support/test_support.cpp)
target_include_directories(formation_api_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
find_package(SQLite3 REQUIRED)  # trajectory_store_test writes an old schema by hand
target_link_libraries(formation_api_tests
  PRIVATE formation::api formation::project_options GTest::gtest_main SQLite::SQLite3)
target_precompile_headers(formation_api_tests PRIVATE <gtest/gtest.h> <nlohmann/json.hpp>
                          <Eigen/Dense>)
# label tsan: the tests the ThreadSanitizer tree runs (docs/testing.md).
gtest_discover_tests(formation_api_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS tsan)

# formation_store_tests: the store on both engines. The PostgreSQL cases run
# on a throw-away cluster that the fixture postgres starts on a loopback port
# and stops at the end (deploy/postgres_cluster.sh), each test in a database
# of its own (api/postgres_test_database.hpp).
set(FORMATION_POSTGRES_DIR ${CMAKE_CURRENT_BINARY_DIR}/postgres)
set(FORMATION_POSTGRES_ENV FORMATION_TEST_POSTGRES_URL_FILE=${FORMATION_POSTGRES_DIR}/url)
add_test(NAME postgres.start
  COMMAND ${PROJECT_SOURCE_DIR}/deploy/postgres_cluster.sh start ${FORMATION_POSTGRES_DIR})
add_test(NAME postgres.stop
  COMMAND ${PROJECT_SOURCE_DIR}/deploy/postgres_cluster.sh stop ${FORMATION_POSTGRES_DIR})
set_tests_properties(postgres.start PROPERTIES FIXTURES_SETUP postgres TIMEOUT 120)
set_tests_properties(postgres.stop PROPERTIES FIXTURES_CLEANUP postgres TIMEOUT 120)
add_executable(formation_store_tests
  api/store_engines_test.cpp
  api/store_leases_test.cpp
  api/store_sweeps_test.cpp
  api/postgres_store_test.cpp
  api/postgres_test_database.cpp)
target_include_directories(formation_store_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(formation_store_tests
  PRIVATE formation::api formation::project_options GTest::gtest_main PkgConfig::LIBPQ)
gtest_discover_tests(formation_store_tests DISCOVERY_TIMEOUT 60
  PROPERTIES FIXTURES_REQUIRED postgres ENVIRONMENT ${FORMATION_POSTGRES_ENV})

# The ThreadSanitizer tree's own check: a program with a data race, whose
# report the test expects (label tsan; built with FORMATION_TSAN only).
if(FORMATION_TSAN)
  find_package(Threads REQUIRED)
  add_executable(tsan_data_race tsan/data_race.cpp)
  target_link_libraries(tsan_data_race PRIVATE formation::project_options Threads::Threads)
  add_test(NAME tsan.reports_a_data_race COMMAND tsan_data_race)
  set_tests_properties(tsan.reports_a_data_race PROPERTIES LABELS tsan
    PASS_REGULAR_EXPRESSION "WARNING: ThreadSanitizer: data race")
endif()

# formation_server_tests: the transport's pure parts (the request gate).
add_executable(formation_server_tests
  server/request_gate_test.cpp)
target_link_libraries(formation_server_tests
  PRIVATE formation::server formation::project_options GTest::gtest_main)
gtest_discover_tests(formation_server_tests DISCOVERY_TIMEOUT 60)

# The real formation-server on port 0, over real HTTP (Python's standard library).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME integration.server
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_server.py
          $<TARGET_FILE:formation-server>)
set_tests_properties(integration.server PROPERTIES LABELS integration TIMEOUT 300)

# Hostile requests over real HTTP and WebSocket: every one answered with a
# problem or a close code, and the server still answering after it.
add_test(NAME integration.hostile
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_hostile.py
          $<TARGET_FILE:formation-server>)
set_tests_properties(integration.hostile PROPERTIES LABELS integration TIMEOUT 300)

# Out of descriptors, over the connection, compute-queue and stream limits,
# a stream client that never reads, unreadable stored documents, SIGTERM
# (runs stopped by it stored interrupted) and kill -9 amid writes.
# The resident-size and descriptor-count checks run in the Release tree only
# (docs/testing.md): under ASan both move on their own.
add_test(NAME integration.resilience
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_resilience.py
          $<TARGET_FILE:formation-server>
          Connections ComputeQueue Proxies Disconnects Stopping KillNine StoredDocuments Buffered)
set_tests_properties(integration.resilience PROPERTIES LABELS integration TIMEOUT 300)
add_test(NAME integration.resilience_memory
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_resilience.py
          $<TARGET_FILE:formation-server> FileDescriptors Streams)
set_tests_properties(integration.resilience_memory PROPERTIES
  LABELS "integration;release_only" TIMEOUT 300)

# A restart after every kind of stored document: each reads back the same
# (documents, trajectories, plots, replays).
# One worst-case run and the reads of its trajectory against the 512 MB bar
# on one request's peak resident size (bench/peak_rss.py --quick; the whole
# benchmark is docs/performance.md's).
add_test(NAME integration.peak_rss
  COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/bench/peak_rss.py $<TARGET_FILE:formation-server>
          --quick)
set_tests_properties(integration.peak_rss PROPERTIES
  LABELS "integration;release_only" TIMEOUT 300)
add_test(NAME integration.restart
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_restart.py
          $<TARGET_FILE:formation-server>)
set_tests_properties(integration.restart PROPERTIES LABELS integration TIMEOUT 300)

# Two servers on one PostgreSQL database (the fixture postgres): what one
# creates, the other reads, replays and deletes.
add_test(NAME integration.shared_database
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_shared_database.py
          $<TARGET_FILE:formation-server>)
set_tests_properties(integration.shared_database PROPERTIES LABELS integration TIMEOUT 300
  FIXTURES_REQUIRED postgres ENVIRONMENT ${FORMATION_POSTGRES_ENV})

# The reference deployment (deploy/deployment.py): PostgreSQL, two replicas
# and nginx, started and stopped by the test itself.
add_test(NAME integration.deployment
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_deployment.py
          $<TARGET_FILE:formation-server>)
set_tests_properties(integration.deployment PROPERTIES LABELS integration TIMEOUT 300)

# The npm packages of the tests: one manifest, tests/integration/package.json,
# pinned by its package-lock.json (docs/testing.md). npm.install copies both
# into the build tree and runs npm ci there, again only when they changed; a
# test that runs Node requires the fixture npm_tools and is told where the
# packages are by FORMATION_NODE_MODULES (tests/integration/npm_tools.py).
set(FORMATION_NPM_DIR ${CMAKE_CURRENT_BINARY_DIR}/npm)
set(FORMATION_NODE_MODULES_ENV FORMATION_NODE_MODULES=${FORMATION_NPM_DIR}/node_modules)
add_test(NAME npm.install
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/npm_ci.py ${FORMATION_NPM_DIR})
set_tests_properties(npm.install PROPERTIES
  FIXTURES_SETUP npm_tools LABELS integration TIMEOUT 900)

# /foxglove watched by @foxglove/ws-protocol's own client (Node, beside the
# npm_tools fixture's node_modules).
add_test(NAME integration.foxglove
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_foxglove.py
          $<TARGET_FILE:formation-server>)
set_tests_properties(integration.foxglove PROPERTIES LABELS integration TIMEOUT 300
  FIXTURES_REQUIRED npm_tools ENVIRONMENT ${FORMATION_NODE_MODULES_ENV})

# The WebSocket streams over real sockets. Debian's interpreter, which has
# python3-websockets (scripts/install-deps.sh), whatever python3 is first
# on PATH.
# SlowReaderTest measures rates and the resident size, so it runs apart
# (release_only, below); a new class of test_stream.py is named here.
add_test(NAME integration.stream
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_stream.py
          $<TARGET_FILE:formation-server> StreamTest CleanupTest)
set_tests_properties(integration.stream PROPERTIES LABELS "integration;tsan" TIMEOUT 600)

# The streams' limits: the start timeout, frame windows in bytes, /foxglove's
# ?start= checked before the upgrade.
add_test(NAME integration.stream_limits
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_stream_limits.py
          $<TARGET_FILE:formation-server>)
set_tests_properties(integration.stream_limits PROPERTIES LABELS integration TIMEOUT 300)

# Tests that measure memory (RSS), throughput or latency under load carry the
# label release_only: their figures hold for the Release build, and the
# sanitizer tree (several times slower, with ASan's own memory) skips them
# (scripts/test.sh runs it with -LE release_only; docs/testing.md).
add_test(NAME integration.stream_slow_reader
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_stream.py
          $<TARGET_FILE:formation-server> SlowReaderTest)
set_tests_properties(integration.stream_slow_reader PROPERTIES
  LABELS "integration;release_only" TIMEOUT 300)

# The Python client and its CLI (clients/python) against the real server.
add_test(NAME integration.python_client
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_python_client.py
          $<TARGET_FILE:formation-server>)
set_tests_properties(integration.python_client PROPERTIES LABELS integration TIMEOUT 300)

# The browser viewer (clients/web) in Debian's Chromium, driven by playwright-core
# from the npm_tools fixture.
add_test(NAME integration.web_viewer
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/test_web_viewer.py
          $<TARGET_FILE:formation-server>)
set_tests_properties(integration.web_viewer PROPERTIES LABELS integration TIMEOUT 300
  FIXTURES_REQUIRED npm_tools ENVIRONMENT ${FORMATION_NODE_MODULES_ENV})

# The runnable examples of the paper (examples/), each verdict checked, against
# a server of their own.
add_test(NAME integration.examples
  COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/examples/run_all.py $<TARGET_FILE:formation-server>)
set_tests_properties(integration.examples PROPERTIES LABELS integration TIMEOUT 300)

# The fuzz targets' replay drivers over their corpus and regression inputs
# (and with FORMATION_FUZZ the libFuzzer binaries): tests/fuzz/.
add_subdirectory(fuzz)

# Every "docs/<name>.md §N" a file cites exists, and nothing cites a
# specification outside the repository; the self-test shows the check fails
# on a bad citation.
add_test(NAME docs.citations
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_citations.py ${CMAKE_SOURCE_DIR})
add_test(NAME docs.citations_self_test
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_citations.py --self-test)
set_tests_properties(docs.citations docs.citations_self_test PROPERTIES LABELS docs TIMEOUT 60)

# api/asyncapi.json, the streams' description: parsed by @asyncapi/parser with
# no error or warning, its channels the server's stream routes, its version
# and license api/openapi.json's. The self-test shows that broken copies of
# it are refused. api/openapi.json linted by Redocly CLI's recommended
# rules: no error and no warning.
set(FORMATION_NODE_RUN /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/integration/npm_tools.py)
add_test(NAME docs.asyncapi
  COMMAND ${FORMATION_NODE_RUN} ${CMAKE_CURRENT_SOURCE_DIR}/docs/validate_asyncapi.mjs
          ${CMAKE_SOURCE_DIR}/api/asyncapi.json ${CMAKE_SOURCE_DIR}/api/openapi.json)
add_test(NAME docs.asyncapi_self_test
  COMMAND ${FORMATION_NODE_RUN} ${CMAKE_CURRENT_SOURCE_DIR}/docs/validate_asyncapi.mjs
          --self-test ${CMAKE_SOURCE_DIR}/api/asyncapi.json)
add_test(NAME docs.openapi_lint
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/docs/openapi_lint.py
          ${CMAKE_SOURCE_DIR}/api/openapi.json)
set_tests_properties(docs.asyncapi docs.asyncapi_self_test docs.openapi_lint PROPERTIES
  LABELS docs TIMEOUT 120 FIXTURES_REQUIRED npm_tools ENVIRONMENT ${FORMATION_NODE_MODULES_ENV})
